"""Benchmark of the on-board command with the safety filter (issue 24): us per command.

For a 2-D integrator (``crossing-2d``, agent 1) and a 2-D unicycle (``obstacle-2d``, agent 1,
with its disc fixed in ``{P}``), one process times, interleaved in rounds so that the load
falls on every variant alike:

- ``off``: the same controller without ``[avoidance]`` (the scenario's system with
  ``avoidance=None``), no neighbours;
- ``far``: with ``[avoidance]`` and 4 neighbours outside the sensing radius (the filter finds
  nobody; the unicycle still checks its obstacle);
- ``near``: with ``[avoidance]`` and 4 neighbours inside the sensing radius, one of them in
  the way, so that the agent's program is solved at every call.

Each variant is called ``--calls`` times per round; the median over all calls is printed with
the load average. Run: ``nice -n 10 .venv/bin/python benchmarks/bench_controller_avoidance.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from coopgvf.model.controller import Controller
from coopgvf.scenario import load_scenario


def cases(name: str):
    """The three controllers of agent 1 of ``name`` and their inputs."""
    sys_ = load_scenario(name).build_system()
    av = sys_.avoidance
    zeta, x, theta = sys_.split(sys_.initial_state())
    uni = hasattr(sys_, "headings_of")
    psi = float(sys_.headings_of(sys_.initial_state())[0]) if uni else None
    own = [float(v) for v in x[0]] + ([psi] if uni else [])
    with_av = Controller.from_system(sys_, 1)
    without = Controller.from_system(dataclasses.replace(sys_, avoidance=None), 1)
    nbr = {j: float(theta[j - 1]) for j in with_av.neighbours}
    ahead = with_av.evaluate(0.0, own, with_av.theta, zeta, nbr).velocity
    ahead = ahead / np.linalg.norm(ahead)
    angles = np.arctan2(ahead[1], ahead[0]) + np.array([0.0, 1.6, 3.1, 4.7])

    def ring(radius):
        rows = x[0] + radius * np.column_stack([np.cos(angles), np.sin(angles)])
        return np.column_stack([rows, angles]) if uni else rows

    near = ring(0.5 * (av.separation + av.sensing_radius))
    far = ring(1.5 * av.sensing_radius)
    status = with_av.evaluate(0.0, own, with_av.theta, zeta, nbr, neighbours=near).filter_status
    assert status != 0, "the near neighbours must make the filter act"
    assert with_av.evaluate(0.0, own, with_av.theta, zeta, nbr, neighbours=far).filter_status == 0
    return {"off": (without, None), "far": (with_av, far), "near": (with_av, near)}, own, zeta, nbr


def timed(ctrl, own, zeta, nbr, neighbours, calls, t0):
    samples = np.empty(calls)
    clock = time.perf_counter
    for k in range(calls):
        t = t0 + 0.02 * k
        start = clock()
        ctrl.command(t, own, zeta, nbr, neighbours=neighbours)
        samples[k] = clock() - start
    return samples


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=500, help="calls per variant and round")
    ap.add_argument("--rounds", type=int, default=10)
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = []
    for label, name in (("2-D integrator (crossing-2d)", "crossing-2d"),
                        ("2-D unicycle (obstacle-2d)", "obstacle-2d")):
        variants, own, zeta, nbr = cases(name)
        samples = {k: [] for k in variants}
        for ctrl, nb in variants.values():  # warm-up
            timed(ctrl, own, zeta, nbr, nb, 100, 0.0)
        for _ in range(args.rounds):
            for key, (ctrl, nb) in variants.items():
                ctrl.reset()
                samples[key].append(timed(ctrl, own, zeta, nbr, nb, args.calls, 0.0))
        med = {k: float(np.median(np.concatenate(v)) * 1e6) for k, v in samples.items()}
        rows.append((label, med, variants["near"][0].compiled))
    load1 = os.getloadavg()[0]
    print(f"load average (1 min) {load0:.2f} at the start, {load1:.2f} at the end; "
          f"{args.rounds} rounds x {args.calls} calls per variant\n")
    print("| agent | compiled command | without [avoidance] (us) | with, 4 neighbours out of "
          "range (us) | with, 4 neighbours in range, filter acting (us) | ratio in range / "
          "without |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for label, med, compiled in rows:
        print(f"| {label} | {compiled} | {med['off']:.1f} | {med['far']:.1f} | "
              f"{med['near']:.1f} | {med['near'] / med['off']:.0f} |")


if __name__ == "__main__":
    main()
