"""A large ring: 500 robots spread evenly over the paper's moving ellipse, fixed-step RK4.

The built-in scenario ``ring-2d`` generates the robots at seeded random positions around the
target and links them in a ring 1-2-...-500-1 whose offsets spread them by a 500th of the
period each. Overrides, as ``coopgvf run --set`` takes them, change it before validation;
here: 500 agents, and the fixed-step RK4 solver (vectorised over agents, and compiled for
closed-form paths on rigid frames) with a 0.01 s step, sampled every 0.1 s.

The robots close in on the path (median path error of a few millimetres after 15 s), while
they still spread out along it: consensus over a ring is diffusive, so the formation settles
on a time scale that grows like N^2, and after 15 s the coordination errors of 500 agents are
still of order 0.5 rad (try ``ring.agents=12``, the built-in default, or a longer ``t_end``).

Run: ``python examples/large_ring.py [OUTDIR]`` (or set ``COOPGVF_OUT``); ``results.nc`` and
``summary.json`` are written there (a new temporary directory when neither is given).
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from coopgvf.outputs.run_data import prepare_output, write_results
from coopgvf.scenario.runner import run
from coopgvf.scenario import load_scenario

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("COOPGVF_OUT") or
           tempfile.mkdtemp(prefix="coopgvf-example-")) / "large_ring"

scenario = load_scenario(
    "ring-2d",
    ["ring.agents=500", "solver.method=rk4", "solver.step=0.01", "solver.output_interval=0.1"],
)
result = run(scenario)
write_results(result, prepare_output(out, force=True), scenario_text=scenario.source_text)

print(f"large ring: {result.n_agents} agents, {result.status} in {result.wall_time:.1f} s, "
      f"final path error median {np.median(result.path_error[-1]):.1e} m, max "
      f"{result.path_error[-1].max():.1e} m, max coordination error "
      f"{np.abs(result.coordination_error[-1]).max():.2f} rad (results in {out})")
