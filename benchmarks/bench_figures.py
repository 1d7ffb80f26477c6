"""Benchmark of a run's figures (coopgvf.outputs.figures) against the targets of issue 23.

Measures, each in fresh subprocesses, medians over ``--repeats``:

(a) ``coopgvf run paper-2d`` with its figures and with ``--no-figures`` (wall clock of the whole
    command, start-up included); target: with figures within 2x the time without;
(b) :func:`~coopgvf.outputs.figures.panels.save_figures` alone (the tree's default formats) on
    ring-2d with 100 and with 10,000 agents (``t_end = 30``, the README's command), the
    simulation done before the clock starts; target: at most 3 s each.

``--baseline SRC`` measures another source tree too (for example the code before a change,
extracted with ``git archive`` and its kernel built in place with ``python setup.py build_ext
--inplace``) in the same run, interleaved, with the same interpreter, so that the medians are
side by side. A baseline case that takes longer than ``--timeout`` seconds is shown as such.

Run: ``.venv/bin/python benchmarks/bench_figures.py [--baseline SRC] [--repeats 3]``; it prints
a Markdown table and exits 1 when a target is missed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN_RATIO = 2.0
FIGURES_S = 3.0

FIGURES = """
import sys, time, tempfile
from coopgvf.outputs.figures.panels import save_figures
from coopgvf.scenario import load_scenario
from coopgvf.scenario.runner import run
result = run(load_scenario("ring-2d", [f"ring.agents={sys.argv[1]}", "t_end=30"]))
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.perf_counter()
    files = save_figures(result, tmp)
    print(time.perf_counter() - t0, len(files))
"""


def _env(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src")
    env["MPLBACKEND"] = "Agg"
    return env


def time_run(tree: Path, figures: bool, timeout: float) -> float:
    """Wall time of ``coopgvf run paper-2d`` (with or without its figures) in ``tree``."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "coopgvf.cli", "run", "paper-2d", "--out",
               f"{tmp}/run", "--quiet", *([] if figures else ["--no-figures"])]
        t0 = time.perf_counter()
        subprocess.run(cmd, env=_env(tree), check=True, timeout=timeout, cwd=tmp,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def time_figures(tree: Path, agents: int, timeout: float) -> float:
    """Seconds :func:`save_figures` takes on ring-2d with ``agents`` (inf: over ``timeout``)."""
    try:
        out = subprocess.run([sys.executable, "-c", FIGURES, str(agents)], env=_env(tree),
                             check=True, timeout=timeout, capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        return float("inf")
    return float(out.stdout.split()[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="another source tree to measure too")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds after which a case counts as not finished")
    args = parser.parse_args(argv)
    trees = {"this": ROOT}
    if args.baseline is not None:
        trees["baseline"] = args.baseline.resolve()
    cases = {
        "run paper-2d, figures (s)": lambda tree: time_run(tree, True, args.timeout),
        "run paper-2d, --no-figures (s)": lambda tree: time_run(tree, False, args.timeout),
        "figures of ring-2d, 100 agents (s)": lambda tree: time_figures(tree, 100, args.timeout),
        "figures of ring-2d, 10,000 agents (s)":
            lambda tree: time_figures(tree, 10_000, args.timeout),
    }
    samples: dict[str, dict[str, list[float]]] = {n: {c: [] for c in cases} for n in trees}
    for _ in range(args.repeats):
        for case, measure in cases.items():
            for name, tree in trees.items():  # interleaved: the same load for every tree
                if samples[name][case] and samples[name][case][-1] == float("inf"):
                    continue  # it timed out once: do not wait for it again
                samples[name][case].append(measure(tree))
    med = {n: {c: statistics.median(v) for c, v in s.items()} for n, s in samples.items()}

    head = "| quantity | this |" + (" baseline |" if "baseline" in trees else "")
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    for case in cases:
        row = f"| {case} | {med['this'][case]:.2f} |"
        if "baseline" in trees:
            base = med["baseline"][case]
            row += f" {base:.2f} |" if base != float("inf") else f" > {args.timeout:.0f} |"
        print(row)
    ok = True
    for name in trees:
        m = med[name]
        ratio = m["run paper-2d, figures (s)"] / m["run paper-2d, --no-figures (s)"]
        print(f"{name}: with figures / without = {ratio:.2f} (target <= {RUN_RATIO})")
        if name == "this":
            ok = ratio <= RUN_RATIO and all(
                m[c] <= FIGURES_S for c in cases if c.startswith("figures"))
    print(f"machine load (1 min) at the end: {os.getloadavg()[0]:.2f}; "
          f"{args.repeats} repeats; targets {'met' if ok else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
