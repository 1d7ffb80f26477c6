"""Calling the field from your own control loop: one robot at 50 Hz integrating its own state.

No ``simulate`` here: the robot runs its own 50 Hz loop. At every tick it reads the target's
state ``zeta`` and rate ``zetadot`` (a prescribed motion stands in for the measurements: the
target drives a circle of radius 4 m at 1 m/s), asks
:func:`coopgvf.model.field.inertial_command` for the command ``(I Xdot, thetadot)``, holds it for
20 ms and integrates its own position and virtual coordinate (forward Euler: a
single-integrator robot, as in the paper, whose velocity is commanded directly). The path
error then settles at a small floor set by the 20 ms hold.

This is the lowest level: the field itself. A dedicated controller API,
``coopgvf.model.controller.Controller``, wraps it for on-board use, with the heading and speed laws
of unicycles, boats and fixed-wing aircraft (see the theory page, section 9).

Run: ``python examples/control_loop.py [OUTDIR]`` (or set ``COOPGVF_OUT``); the log
``control_loop.csv`` (t, x, y, theta, path error) is written there (a new temporary
directory when neither is given).
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from coopgvf.model.field import GuidingField, inertial_command
from coopgvf.model.targets import Prescribed
from coopgvf.model.paths import Ellipse

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("COOPGVF_OUT") or
           tempfile.mkdtemp(prefix="coopgvf-example-"))
out.mkdir(parents=True, exist_ok=True)

field = GuidingField(Ellipse(2.0, 1.0), k=1.0)  # the paper's ellipse, in the target's frame
target = Prescribed(["4*cos(0.25*t)", "4*sin(0.25*t)", "0.25*t + pi/2"])
frame = target.transform()  # the target's rigid frame, {I} -> {P}

rate = 50.0  # Hz
dt = 1.0 / rate
x = np.array([[6.0, 3.0]])  # the robot's position in {I}, shape (1, 2): one robot
theta = np.array([0.0])  # its virtual coordinate
log = []
for tick in range(int(20.0 * rate) + 1):
    t = tick * dt
    zeta = target.state(t)  # "measured" target pose (x_d, y_d, psi) ...
    zetadot = target.derivative(t, zeta)  # ... and its rate
    error = np.linalg.norm(frame.forward(x, zeta, t) - field.path.evaluate(theta), axis=-1)
    log.append([t, *x[0], theta[0], error[0]])
    velocity, thetadot = inertial_command(field, frame, x, theta, zeta, zetadot, t)
    x = x + dt * velocity  # the robot moves at the commanded velocity for one tick
    theta = theta + dt * thetadot

np.savetxt(out / "control_loop.csv", log, delimiter=",", header="t,x,y,theta,path_error",
           comments="")
print(f"control loop at {rate:g} Hz: path error {log[0][-1]:.2f} m at t = 0, "
      f"{log[-1][-1]:.1e} m at t = {log[-1][0]:g} s (log in {out / 'control_loop.csv'})")
