"""Vehicles flying the guiding field on board: one controller per vehicle at 50 Hz.

Each vehicle runs :class:`coopgvf.model.controller.Controller` in its own fixed-rate loop. At every
20 ms tick it knows the time, its own state (position and heading), the target's state and the
``theta`` its neighbours broadcast at the previous tick; ``command`` returns its heading-rate
and speed command (roll, climb rate and airspeed for a fixed-wing aircraft) and its updated
``theta``, which it broadcasts. The vehicle then holds the command for 20 ms (a stand-in for the
real vehicle: its kinematics are integrated here, the heading at the middle of the tick), and
the target moves by its own model (RK4).

Two runs: the paper's 2-D case with two unicycles (built-in ``paper-2d-unicycle``) and its 3-D
case scaled for four small fixed-wing UAVs (``paper-3d-fixed-wing``). The path errors settle at
a floor set by the 20 ms hold; the median cost of one command is printed.

Run: ``python examples/vehicle_control_loop.py [OUTDIR]`` (or set ``COOPGVF_OUT``); the logs
``<scenario>.csv`` (t, then x, y[, z], heading, theta and path error of every vehicle) are
written there (a new temporary directory when neither is given).
"""

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coopgvf.model.controller import target_rate
from coopgvf.scenario import load_scenario

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("COOPGVF_OUT") or
           tempfile.mkdtemp(prefix="coopgvf-example-"))
out.mkdir(parents=True, exist_ok=True)

RATE = 50.0  # Hz
DT = 1.0 / RATE


def fly(name: str) -> None:
    scenario = load_scenario(name)
    system = scenario.build_system()  # only to read the start and the target's model
    n = system.dim
    # on board: one controller per vehicle, built from the scenario file
    controllers = [scenario.controller(i + 1, rate=RATE)
                   for i in range(system.n_agents)]
    vehicles = [np.array([*system.positions[i], system.headings[i]])
                for i in range(system.n_agents)]
    target, zeta = target_rate(system.kinematics), system.kinematics.initial_state()
    path, frame = system.field.path, system.transform
    log, costs = [], []
    n_ticks = round(scenario.t_end * RATE)
    for tick in range(n_ticks + 1):
        t = tick * DT
        heard = {c.agent: c.theta for c in controllers}  # last tick's broadcasts
        row = [t]
        commands = []
        for ctrl, own in zip(controllers, vehicles, strict=True):
            err = np.linalg.norm(frame.forward(own[:n], zeta, t) - path.evaluate(ctrl.theta))
            row += [*own, ctrl.theta, err]
            start = time.perf_counter()
            commands.append(ctrl.command(t, own, zeta, heard))  # also advances ctrl.theta
            costs.append(time.perf_counter() - start)
        log.append(row)
        if tick == n_ticks:
            break
        for own, cmd in zip(vehicles, commands, strict=True):  # each vehicle holds its command
            psi = own[n] + 0.5 * DT * cmd.turn_rate
            horizontal = np.hypot(cmd.velocity[0], cmd.velocity[1])
            own[0] += DT * horizontal * np.cos(psi)
            own[1] += DT * horizontal * np.sin(psi)
            if n == 3:
                own[2] += DT * cmd.climb_rate
            own[n] = psi + 0.5 * DT * cmd.turn_rate
        k1 = target(t, zeta)  # and the target moves
        k2 = target(t + DT / 2, zeta + DT / 2 * k1)
        k3 = target(t + DT / 2, zeta + DT / 2 * k2)
        k4 = target(t + DT, zeta + DT * k3)
        zeta = zeta + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    axes = ["x", "y", "z"][:n]
    header = ["t"] + [f"{k}{i + 1}" for i in range(system.n_agents)
                      for k in [*axes, "heading", "theta", "path_error"]]
    np.savetxt(out / f"{name}.csv", log, delimiter=",", header=",".join(header), comments="")
    final = np.array(log[-1][1:]).reshape(system.n_agents, -1)[:, -1]
    form = system.formation
    thetas = np.array([c.theta for c in controllers])
    coord = np.max(np.abs(form.edge_errors(thetas))) if form is not None else 0.0
    print(f"{name}: {system.n_agents} vehicles at {RATE:g} Hz for {scenario.t_end:g} s: final "
          f"path error {final.max():.2e} m, coordination error {coord:.1e}; "
          f"{np.median(costs) * 1e6:.0f} us per command (median)")


for scenario_name in ("paper-2d-unicycle", "paper-3d-fixed-wing"):
    fly(scenario_name)
print(f"logs in {out}")
