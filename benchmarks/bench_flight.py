"""The real-time factor of the whole ``coopgvf run escort-c172`` command, as a user runs it.

Run on demand (not part of the test suite; about a minute)::

    .venv/bin/python benchmarks/bench_flight.py             # 3 runs of each
    .venv/bin/python benchmarks/bench_flight.py --repeat 5

It runs the command (start-up, 300 s of flight of four c172x on JSBSim, results.nc and the
figures: the default settings) and the same with ``--no-figures`` beside it, alternately, in
fresh temporary folders, and reports for each the median wall time, the real-time factor
(flown time over wall time), the median CPU time the command used (user + system: less
sensitive than the wall time to the other work on a shared machine) and the flight's own
real-time factor (``results.nc``'s ``real_time_factor``: the flight loop alone). The load
average is printed beside them: on a loaded machine the wall time grows with it.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import xarray as xr

from coopgvf.scenario import load_scenario


def _once(exe: Path, figures: bool) -> tuple[float, float, float]:
    """``(wall s, cpu s, flight real-time factor)`` of one run of the command."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(exe), "run", "escort-c172", "--out", f"{tmp}/out", "--quiet"]
        if not figures:
            cmd.append("--no-figures")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=tmp)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        with xr.open_dataset(f"{tmp}/out/results.nc") as ds:
            flight = float(ds.attrs["real_time_factor"])
    return wall, cpu, flight


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    exe = Path(sys.executable).with_name("coopgvf")
    t_end = load_scenario("escort-c172").t_end
    runs: dict[str, list[tuple[float, float, float]]] = {"figures": [], "no figures": []}
    loads = [os.getloadavg()[0]]
    for _ in range(args.repeat):
        for label in runs:
            runs[label].append(_once(exe, label == "figures"))
            loads.append(os.getloadavg()[0])
    for label, rows in runs.items():
        walls = [r[0] for r in rows]
        wall = statistics.median(walls)
        print(f"coopgvf run escort-c172 ({label}): wall {wall:.2f} s median of "
              f"{[round(w, 2) for w in walls]} -> {t_end / wall:.1f}x real time; CPU "
              f"{statistics.median(r[1] for r in rows):.2f} s; the flight alone "
              f"{statistics.median(r[2] for r in rows):.1f}x")
    print(f"load average (1 min) during the runs: {min(loads):.2f}-{max(loads):.2f} on "
          f"{os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
