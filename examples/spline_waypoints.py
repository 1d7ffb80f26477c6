"""A spline path through waypoints: four robots patrol a closed racetrack around a moored ship.

``SplinePath(waypoints, closed=True)`` is a periodic cubic spline (C2 everywhere) through the
points and back to the first; ``theta`` is the cumulative chord length, so the robots move at
an almost uniform speed and the period is the length of the loop (m). The target rocks
slowly about its mooring (a prescribed heading), which the field compensates.

Run: ``python examples/spline_waypoints.py [OUTDIR]`` (or set ``COOPGVF_OUT``); the summary
figure is written there (a new temporary directory when neither is given).
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import coopgvf as cg
from coopgvf.outputs.figures.panels import plot_summary

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("COOPGVF_OUT") or
           tempfile.mkdtemp(prefix="coopgvf-example-"))
out.mkdir(parents=True, exist_ok=True)

# a racetrack of six waypoints in the ship's frame {P}, metres
waypoints = [[6.0, 0.0], [4.0, 3.0], [-4.0, 3.0], [-6.0, 0.0], [-4.0, -3.0], [4.0, -3.0]]
path = cg.SplinePath(waypoints, closed=True)

# the ship stays at the origin and yaws by +-0.2 rad every 20 s
ship = cg.Prescribed(["0", "0", "0.2*sin(2*pi*t/20)"])

system = cg.CooperativeSystem(
    cg.GuidingField(path, k=1.0),
    ship,
    positions=[[8.0, 2.0], [0.0, 6.0], [-8.0, -1.0], [1.0, -6.0]],
    thetas=[0.0, 0.0, 0.0, 0.0],
    formation=cg.Formation.ring(4, path.period),  # a quarter of the loop between neighbours
    k_c=0.5,
)
result = cg.simulate(system, 40.0, cg.Adaptive(rtol=1e-8, atol=1e-10))

plot_summary(result).savefig(out / "spline_waypoints.png", dpi=80)
theta = result.theta[-1]
spacing = (theta[:-1] - theta[1:]) % path.period  # theta_i - theta_(i+1), along the loop
print(f"spline through {len(waypoints)} waypoints (loop {path.period:.2f} m): {result.status}, "
      f"max final path error {result.path_error[-1].max():.1e} m, spacing along the loop "
      f"{np.round(spacing, 2).tolist()} m (figure in {out})")
