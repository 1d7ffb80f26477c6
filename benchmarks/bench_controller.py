"""Benchmark of the on-board controller (coopgvf.model.controller) against its targets.

Measures, each in fresh subprocesses:

(a) importing ``coopgvf.model.controller`` and building one controller (``paper-2d-unicycle``,
    agent 1), from the first import to the built controller; target <= 0.25 s (wall clock;
    the process's CPU time is shown too, which a loaded machine inflates less);
(b) one ``Controller.command`` call, median over many calls, for the 2-D unicycle
    (``paper-2d-unicycle``; target <= 8 us) and the 3-D fixed-wing (``paper-3d-fixed-wing``;
    target <= 12 us), the inputs of ``tests/test_controller.py`` before it lost its timing;
(a') the same start-up for a controller built from objects instead of a scenario file (no
    pydantic imported): a second figure, shown without a target;
(c) with ``--fresh-install``: a new venv, ``pip install`` of this checkout, and which of numba
    and llvmlite ``pip list`` shows (neither is expected).

``--baseline SRC`` runs (a) and (b) also on another source tree (for example the code before a
change, extracted with ``git archive`` and its kernel built in place) in the same run,
interleaved, with the same interpreter, so that medians and ratios are side by side.

Run: ``.venv/bin/python benchmarks/bench_controller.py [--baseline SRC] [--fresh-install]``;
it prints a Markdown table (benchmarks/RESULTS.md keeps the last run) and exits 1 when a
target is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"startup_s": 0.25, "unicycle_2d_us": 8.0, "fixed_wing_3d_us": 12.0}

STARTUP = """
import time
t0, c0 = time.perf_counter(), time.process_time()
from coopgvf.model.controller import Controller
from coopgvf.scenario import load_scenario
ctrl = load_scenario("paper-2d-unicycle").controller(1)
print(time.perf_counter() - t0, time.process_time() - c0)
"""

STARTUP_OBJECTS = """
import time
t0, c0 = time.perf_counter(), time.process_time()
from coopgvf.model.controller import Controller
from coopgvf.model.field import GuidingField
from coopgvf.model.targets import Unicycle
from coopgvf.model.paths import Ellipse
from coopgvf.model.vehicles import UnicycleModel
ctrl = Controller(GuidingField(Ellipse(2.0, 1.0), k=1.0),
                  Unicycle([0.0, 0.0], 0.0, speed=0.2, turn_rate=0.1), UnicycleModel(speed=1.0),
                  neighbours=[(2, 1.0, 1.0)], k_c=1.0, agent=1)
print(time.perf_counter() - t0, time.process_time() - c0)
"""

COMMAND = """
import json, time
import numpy as np
from coopgvf.scenario import load_scenario

def median_us(ctrl, own, zeta, nbr, n):
    for k in range(200):  # warm the caches (and compile, for a JIT)
        ctrl.command(0.02 * k, own, zeta, nbr)
    samples = np.empty(n)
    clock = time.perf_counter
    for k in range(n):
        start = clock()
        ctrl.command(0.02 * k, own, zeta, nbr)
        samples[k] = clock() - start
    return float(np.median(samples) * 1e6)

N = {n}
c2 = load_scenario("paper-2d-unicycle").controller(1)
us2 = median_us(c2, [2.0, 1.0, 0.3], np.array([0.0, 0.0, 0.7]), {{2: 0.1}}, N)
c3 = load_scenario("paper-3d-fixed-wing").controller(2)
us3 = median_us(c3, [23.0, 23.0, 100.0, 0.8], np.array([0.0, 0.0, 123.0, 0.0, 0.0, 0.7]),
                {{1: 0.0, 3: 0.0}}, N)
print(json.dumps({{"unicycle_2d_us": us2, "fixed_wing_3d_us": us3,
                  "compiled": [c2.compiled, c3.compiled]}}))
"""


def _run(code: str, src: Path | None) -> str:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = str(src)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    return out.stdout.strip().splitlines()[-1]


def measure(src: Path | None, calls: int) -> dict[str, list[float]]:
    """One round of (a) and (b) for the tree ``src`` (None: the installed coopgvf)."""
    wall, cpu = (float(v) for v in _run(STARTUP, src).split())
    objects = float(_run(STARTUP_OBJECTS, src).split()[0])
    cmd = json.loads(_run(COMMAND.format(n=calls), src))
    return {"startup_s": wall, "startup_cpu_s": cpu, "startup_objects_s": objects,
            "unicycle_2d_us": cmd["unicycle_2d_us"],
            "fixed_wing_3d_us": cmd["fixed_wing_3d_us"], "compiled": cmd["compiled"]}


def fresh_install() -> list[str]:
    """pip install this checkout into a new venv; the packages of numba/llvmlite it lists."""
    with tempfile.TemporaryDirectory(prefix="coopgvf-venv-") as tmp:
        venv = Path(tmp) / "v"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        pip = venv / "bin" / "pip"
        subprocess.run([str(pip), "install", "--quiet", str(ROOT)], check=True)
        listed = subprocess.run([str(pip), "list"], capture_output=True, text=True,
                                check=True).stdout
    names = [line.split()[0].lower() for line in listed.splitlines()[2:] if line.split()]
    return [n for n in names if n in ("numba", "llvmlite")]


def _median(values: list[float]) -> float:
    s = sorted(values)
    k = len(s) // 2
    return s[k] if len(s) % 2 else 0.5 * (s[k - 1] + s[k])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="another source tree to measure too")
    parser.add_argument("--repeats", type=int, default=5, help="fresh processes per measure")
    parser.add_argument("--calls", type=int, default=20000, help="commands per median")
    parser.add_argument("--fresh-install", action="store_true",
                        help="also pip install this checkout into a new venv (minutes)")
    args = parser.parse_args(argv)
    trees: dict[str, Path | None] = {"this": None}
    if args.baseline is not None:
        trees["baseline"] = args.baseline.resolve()
    rounds: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(args.repeats):  # interleaved, so that load on the machine hits both
        for name, src in trees.items():
            rounds[name].append(measure(src, args.calls))
    extra = ["startup_cpu_s", "startup_objects_s"]
    medians = {name: {key: _median([r[key] for r in rs]) for key in [*TARGETS, *extra]}
               for name, rs in rounds.items()}
    labels = {"startup_s": "import coopgvf.model.controller + build one controller, s",
              "unicycle_2d_us": "one command, 2-D unicycle (paper-2d-unicycle), us",
              "fixed_wing_3d_us": "one command, 3-D fixed-wing (paper-3d-fixed-wing), us"}
    head = "| measure | target | this tree |"
    rule = "| --- | ---: | ---: |"
    if "baseline" in trees:
        head += " baseline | ratio this / baseline |"
        rule += " ---: | ---: |"
    print(f"medians of {args.repeats} fresh processes ({args.calls} calls per command median); "
          f"compiled: {rounds['this'][0]['compiled']}")
    print()
    print(head)
    print(rule)
    ok = True
    for key, target in TARGETS.items():
        mine = medians["this"][key]
        ok &= mine <= target
        row = f"| {labels[key]} | <= {target:g} | {mine:.3g} |"
        if "baseline" in trees:
            base = medians["baseline"][key]
            row += f" {base:.3g} | {mine / base:.2f} |"
        print(row)
    for key, label in (("startup_cpu_s", "import + build: CPU time of the process, s"),
                       ("startup_objects_s", "import + build from objects, no scenario file "
                                             "(second figure), s")):
        mine = medians["this"][key]
        row = f"| {label} | | {mine:.3g} |"
        if "baseline" in trees:
            base = medians["baseline"][key]
            row += f" {base:.3g} | {mine / base:.2f} |"
        print(row)
    if args.fresh_install:
        found = fresh_install()
        ok &= not found
        print()
        print(f"fresh `pip install` into a new venv: numba/llvmlite installed: {found or 'none'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
