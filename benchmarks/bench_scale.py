"""Scale benchmarks: ``coopgvf run`` at its default outputs against the compiled C yardstick,
the same run without outputs, and a batch of runs.

Run on demand (not part of the test suite)::

    .venv/bin/python benchmarks/bench_scale.py            # N = 10 ... 100,000, 3 repeats
    .venv/bin/python benchmarks/bench_scale.py --quick    # N up to 10,000, 2 repeats

It builds ``benchmarks/limit2d.c`` (the project's C yardstick: ring-2d hand-coded, RK4, nothing
stored; see its header) with ``gcc -O3 -march=native`` in a temporary
directory and, for each N, measures side by side (the three commands one after the other,
repeated ``--repeat`` times, medians reported):

- C: ``limit2d N STEPS DT`` (its own integration loop, start-up excluded by the C code);
- the user's command, start-up and outputs included::

      coopgvf run ring-2d --set ring.agents=N --set t_end=30 --set solver.method=rk4
          --set solver.step=0.01 --no-figures

  at the scenario's default outputs (a sample every 0.1 s: 301 samples of every agent,
  ``results.nc`` and ``summary.json``);
- the same command storing two samples only (``solver.output_interval = t_end``): the
  output-free figure. "outputs" is the difference of the two, the cost of sampling,
  deriving and writing the 301 samples.

For each it reports the peak memory (maximum resident set) of the command's own process
(``os.wait4``) and the size of ``results.nc``. Then a batch of paper-2d runs with random
starts integrated together (``simulate_batch``, RK4), per agent-step against the yardstick at
the same number of agents and steps.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: The C yardstick, the project's own (benchmarks/limit2d.c)
C_SOURCE = HERE / "limit2d.c"
COOPGVF = [sys.executable, "-m", "coopgvf.cli"]


def build_c(directory: Path) -> Path | None:
    gcc = shutil.which("gcc")
    source = C_SOURCE
    if gcc is None:
        print("no gcc: the C columns are skipped")
        return None
    exe = directory / "limit2d"
    subprocess.run([gcc, "-O3", "-march=native", "-o", str(exe), str(source), "-lm"],
                   check=True)
    return exe


def time_c(exe: Path, n: int, steps: int, dt: float) -> float:
    """Seconds of the yardstick's integration loop."""
    out = subprocess.run([str(exe), str(n), str(steps), str(dt)], capture_output=True,
                         text=True, check=True).stdout
    return float(out.split("wall=")[1].split("s")[0])


def run_child(argv: list[str]) -> tuple[float, float]:
    """(wall seconds, peak RSS in MB) of one child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, argv)
    return wall, usage.ru_maxrss / 1024


def time_run(n: int, t_end: float, dt: float, outputs: bool, tmp: Path) -> dict[str, float]:
    """The user's command; ``outputs`` false stores two samples only."""
    out = tmp / f"run-{n}-{int(outputs)}"
    args = ["run", "ring-2d", "--set", f"ring.agents={n}", "--set", f"t_end={t_end:g}",
            "--set", "solver.method=rk4", "--set", f"solver.step={dt:g}", "--no-figures",
            "--quiet", "--out", str(out), "--force"]
    if not outputs:
        args += ["--set", f"solver.output_interval={t_end:g}"]
    wall, rss = run_child([*COOPGVF, *args])
    summary = json.loads((out / "summary.json").read_text())
    size = (out / "results.nc").stat().st_size / 1e6
    shutil.rmtree(out)
    return {"wall": wall, "inside": summary["wall_time_s"], "rss": rss, "size": size}


def swarm(exe, sizes, steps, dt, repeat, tmp, large_repeat=None):
    t_end = steps * dt
    print(f"\n## Swarm: `coopgvf run ring-2d`, RK4, {steps} steps of {dt:g} s, "
          f"--no-figures (medians of {repeat}"
          + (f"; {large_repeat} from N = 100,000" if large_repeat else "") + ")\n")
    print("| N | C s | run s | run / C | output-free run s | output-free / C | outputs s "
          "| inside simulation / C | peak RSS MB | output-free RSS MB | results.nc MB |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    for n in sizes:
        cs, full, bare = [], [], []
        times = repeat if n < 100_000 or large_repeat is None else large_repeat
        for _ in range(times):  # side by side: C, with outputs, without
            if exe is not None:
                cs.append(time_c(exe, n, steps, dt))
            full.append(time_run(n, t_end, dt, True, tmp))
            bare.append(time_run(n, t_end, dt, False, tmp))
        c = statistics.median(cs) if cs else float("nan")

        def med(runs, key):
            return statistics.median(r[key] for r in runs)

        w, wb = med(full, "wall"), med(bare, "wall")
        row = {"n": n, "c": c, "run": w, "bare": wb, "outputs": w - wb,
               "inside": med(full, "inside"), "rss": max(r["rss"] for r in full),
               "rss_bare": max(r["rss"] for r in bare), "size": med(full, "size")}
        rows.append(row)
        print(f"| {n:,} | {c:.3f} | {w:.3f} | {w / c:.2f} | {wb:.3f} | {wb / c:.2f} | "
              f"{w - wb:.2f} | {row['inside'] / c:.2f} | {row['rss']:.0f} | "
              f"{row['rss_bare']:.0f} | {row['size']:.1f} |", flush=True)
    return rows


def small(repeat, tmp):
    runs = []
    for _ in range(repeat):
        wall, rss = run_child([*COOPGVF, "run", "paper-2d", "--no-figures", "--quiet",
                               "--out", str(tmp / "small"), "--force"])
        inside = json.loads((tmp / "small" / "summary.json").read_text())["wall_time_s"]
        runs.append((wall, inside, rss))
    print(f"\n## Small run: coopgvf run paper-2d --no-figures (medians of {repeat})\n")
    print(f"- end to end (Python start-up included): "
          f"{statistics.median(r[0] for r in runs):.2f} s, peak RSS "
          f"{max(r[2] for r in runs):.0f} MB")
    print("- inside the simulation (DOP853, rtol 1e-10; includes importing scipy.integrate): "
          f"{statistics.median(r[1] for r in runs):.3f} s")


def batch(exe, n_runs, repeat, steps=1500, dt=0.01):
    import numpy as np

    from coopgvf.engine.simulate import simulate_batch
    from coopgvf.engine.solvers import RK4
    from coopgvf.engine.system import CooperativeSystem
    from coopgvf.scenario import load_scenario

    base = load_scenario("paper-2d").build_system()
    rng = np.random.default_rng(0)
    systems = [
        CooperativeSystem(base.field, base.kinematics, rng.uniform(-3, 3, (2, 2)),
                          [0.0, 0.0], base.formation, base.k_c)
        for _ in range(n_runs)
    ]
    n_agents = sum(s.n_agents for s in systems)
    t_end = steps * dt
    kw = {"output_interval": 0.1}
    simulate_batch(systems[:2], t_end, RK4(dt), **kw)  # load the compiled code once
    together, cs = [], []
    for _ in range(repeat):
        if exe is not None:
            cs.append(time_c(exe, n_agents, steps, dt))
        t0 = time.perf_counter()
        res = simulate_batch(systems, t_end, RK4(dt), **kw)
        together.append(time.perf_counter() - t0)
    worst = max(float(np.max(r.path_error[-1])) for r in res)
    t = statistics.median(together)
    c = statistics.median(cs) if cs else float("nan")
    per = 1e9 / (n_agents * steps)
    print(f"\n## Batch: {n_runs} runs of paper-2d with random starts, simulate_batch, RK4 "
          f"{steps} steps of {dt:g} s, a sample every 0.1 s (medians of {repeat})\n")
    print(f"- together: {t:.3f} s = {t * per:.1f} ns per agent-step ({n_agents} agents), "
          "derived quantities of every run included")
    print(f"- C yardstick at {n_agents} agents, {steps} steps: {c:.3f} s = {c * per:.1f} ns "
          "per agent-step")
    print(f"- ratio: {t / c:.2f}")
    print(f"- worst final path error over the batch: {worst:.2e} m")


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load: " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="N up to 10,000, 2 repeats")
    p.add_argument("--repeat", type=int, default=None)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--dt", type=float, default=0.01)
    p.add_argument("--sizes", type=int, nargs="*", default=None)
    p.add_argument("--large-repeat", type=int, default=None,
                   help="repeats for N >= 100,000 (default: --repeat)")
    p.add_argument("--batch", type=int, default=1000, help="runs in the batch (0: none)")
    a = p.parse_args()
    repeat = a.repeat or (2 if a.quick else 3)
    sizes = a.sizes or ([10, 100, 1000, 10000] + ([] if a.quick else [100000]))
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    print(f"before: {uptime()}")
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        tmp_path = Path(tmp)
        exe = build_c(tmp_path)
        subprocess.run([*COOPGVF, "run", "ring-2d", "--set", "t_end=0.1", "--out",
                        str(tmp_path / "warm"), "--quiet", "--no-figures"], check=True)
        swarm(exe, sizes, a.steps, a.dt, repeat, tmp_path, a.large_repeat)
        small(repeat, tmp_path)
        if a.batch:
            batch(exe, a.batch, repeat)
    print(f"\nafter: {uptime()}")


if __name__ == "__main__":
    main()
