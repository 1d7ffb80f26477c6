"""Scale benchmarks: coopgvf against the compiled C yardstick, small runs, and batches.

Run on demand (not part of the test suite)::

    .venv/bin/python benchmarks/bench_scale.py            # full table
    .venv/bin/python benchmarks/bench_scale.py --quick    # N up to 10,000, fewer repeats

It builds ``../shared/bench/limit2d.c`` with ``gcc -O3 -march=native`` when gcc is present and,
for each N, times in the same run (medians of ``--repeat`` runs, interleaved):

- C: ``limit2d N STEPS DT`` (its own integration loop; start-up excluded by the C code);
- coopgvf: the whole ``coopgvf run ring-2d`` command (start-up included) with fixed-step RK4
  at the same N, steps and step, and the time inside the simulation (``summary.json``);
- peak memory (max RSS) of the coopgvf command.

Then the small run (``coopgvf run paper-2d --no-figures``, end to end and inside the
simulation) and a batch of runs of paper-2d with random starts integrated together
(``simulate_batch``) against the same runs one by one (``simulate``, RK4).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
C_SOURCE = ROOT.parent / "shared" / "bench" / "limit2d.c"
BUILD = HERE / "build"
COOPGVF = [sys.executable, "-m", "coopgvf.cli"]


def build_c() -> Path | None:
    gcc = shutil.which("gcc")
    if gcc is None or not C_SOURCE.is_file():
        print("gcc or the C yardstick is missing: C columns skipped")
        return None
    BUILD.mkdir(exist_ok=True)
    exe = BUILD / "limit2d"
    subprocess.run([gcc, "-O3", "-march=native", "-o", str(exe), str(C_SOURCE), "-lm"],
                   check=True)
    return exe


def time_c(exe: Path, n: int, steps: int, dt: float) -> float:
    out = subprocess.run([str(exe), str(n), str(steps), str(dt)], capture_output=True,
                         text=True, check=True).stdout
    return float(out.split("ns_per_agent_step=")[1].split()[0])


def time_cli(args: list[str]) -> tuple[float, float, float]:
    """(wall seconds of the whole command, seconds inside the simulation, max RSS in MB)."""
    with tempfile.TemporaryDirectory() as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        t0 = time.perf_counter()
        subprocess.run([*COOPGVF, *args, "--out", tmp + "/o", "--quiet", "--no-figures"],
                       check=True)
        wall = time.perf_counter() - t0
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        inside = json.loads((Path(tmp) / "o" / "summary.json").read_text())["wall_time_s"]
    # ru_maxrss of children is the max over all children so far: report it only if it grew
    return wall, inside, max(rss, before) / 1024


def swarm(exe, sizes, steps, dt, repeat):
    print(f"\n## Swarm: ring-2d, fixed-step RK4, {steps} steps of {dt} s "
          f"(medians of {repeat})\n")
    print("| N | C ns/agent-step | coopgvf run ns/agent-step | ratio | inside simulation "
          "ns/agent-step | ratio | start-up + output s | peak RSS MB |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    t_end = steps * dt
    for n in sizes:
        cs, walls, insides, rss = [], [], [], 0.0
        for _ in range(repeat):
            if exe is not None:
                cs.append(time_c(exe, n, steps, dt))
            w, i, r = time_cli(["run", "ring-2d", "--set", f"ring.agents={n}",
                                "--set", f"t_end={t_end}", "--set", "solver.method=rk4",
                                "--set", f"solver.step={dt}",
                                "--set", f"solver.output_interval={t_end}"])
            walls.append(w)
            insides.append(i)
            rss = max(rss, r)
        per = 1e9 / (n * steps)
        c = statistics.median(cs) if cs else float("nan")
        w, i = statistics.median(walls) * per, statistics.median(insides) * per
        print(f"| {n:,} | {c:.1f} | {w:.1f} | {w / c:.2f} | {i:.1f} | {i / c:.2f} | "
              f"{statistics.median(walls) - statistics.median(insides):.2f} | {rss:.0f} |")


def small(repeat):
    walls, insides = [], []
    for _ in range(repeat):
        w, i, _ = time_cli(["run", "paper-2d"])
        walls.append(w)
        insides.append(i)
    print(f"\n## Small run: coopgvf run paper-2d --no-figures (medians of {repeat})\n")
    print(f"- end to end (Python start-up included): {statistics.median(walls):.2f} s")
    print("- inside the simulation (DOP853, rtol 1e-10; includes importing scipy.integrate): "
          f"{statistics.median(insides):.3f} s")


def batch(n_runs, repeat):
    import numpy as np

    from coopgvf.scenario import load_scenario
    from coopgvf.simulation import CooperativeSystem, simulate, simulate_batch

    base = load_scenario("paper-2d").build_system()
    rng = np.random.default_rng(0)
    systems = [
        CooperativeSystem(base.field, base.kinematics, rng.uniform(-3, 3, (2, 2)),
                          [0.0, 0.0], base.formation, base.k_c)
        for _ in range(n_runs)
    ]
    kw = {"step": 0.01, "output_interval": 0.1}
    simulate_batch(systems[:2], 15.0, **kw)  # load the compiled code once
    simulate(systems[0], 15.0, method="rk4", **kw)
    together, alone = [], []
    sample = systems[: min(50, n_runs)]
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate_batch(systems, 15.0, **kw)
        together.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for s in sample:
            simulate(s, 15.0, method="rk4", **kw)
        alone.append((time.perf_counter() - t0) * n_runs / len(sample))
    worst = max(float(np.max(r.path_error[-1])) for r in res)
    t, a = statistics.median(together), statistics.median(alone)
    print(f"\n## Batch: {n_runs} runs of paper-2d with random starts, RK4 0.01 s, 15 s "
          f"(medians of {repeat})\n")
    print(f"- together (simulate_batch): {t:.2f} s")
    print(f"- one by one (simulate, in one process; {len(sample)} timed, scaled): {a:.2f} s")
    print(f"- ratio one-by-one / together: {a / t:.1f}")
    print(f"- worst final path error over the batch: {worst:.2e} m")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--repeat", type=int, default=None)
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--dt", type=float, default=0.01)
    a = p.parse_args()
    repeat = a.repeat or (2 if a.quick else 3)
    sizes = [10, 100, 1000, 10000] + ([] if a.quick else [100000])
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    exe = build_c()
    subprocess.run([*COOPGVF, "run", "ring-2d", "--set", "t_end=0.1", "--out",
                    tempfile.mkdtemp() + "/warm", "--quiet", "--no-figures"], check=True)
    swarm(exe, sizes, a.steps, a.dt, repeat)
    small(repeat)
    batch(100 if a.quick else 1000, repeat)


if __name__ == "__main__":
    main()
