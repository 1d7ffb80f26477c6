"""A path from formulas: three robots spread evenly over a three-petalled curve.

The path is written as text, ``f(theta) = ((2 + cos 3 theta) cos theta, (2 + cos 3 theta)
sin theta)`` in the frame of a target that drives a slow circle; its derivatives are exact
(sympy), so nothing but the formulas is needed. A ring graph spreads the three robots by a
third of the period each.

Run: ``python examples/custom_path_formulas.py [OUTDIR]`` (or set ``COOPGVF_OUT``); the summary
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

# the path, from formulas in theta (closed, period 2 pi: give it so the ring can use it)
path = cg.ExpressionPath("(2 + cos(3*theta))*cos(theta)", "(2 + cos(3*theta))*sin(theta)",
                         period=2 * np.pi)

# a target driving a circle of radius 10 m at 1 m/s, carrying the path with it
target = cg.Unicycle(position=[0.0, 0.0], heading=0.0, speed=1.0, turn_rate=0.1)

system = cg.CooperativeSystem(
    cg.GuidingField(path, k=1.0),
    target,
    positions=[[4.0, 0.0], [0.0, 4.0], [-3.0, -3.0]],
    thetas=[0.0, 0.0, 0.0],
    formation=cg.Formation.ring(3, path.period),  # offsets 2 pi / 3, summing to 0 round the ring
    k_c=1.0,
)
result = cg.simulate(system, 20.0, cg.Adaptive(rtol=1e-8, atol=1e-10))

plot_summary(result).savefig(out / "custom_path_formulas.png", dpi=80)
print(f"custom path from formulas: {result.status}, max final path error "
      f"{result.path_error[-1].max():.1e} m, max coordination error "
      f"{np.abs(result.coordination_error[-1]).max():.1e} rad (figure in {out})")
