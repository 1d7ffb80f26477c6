"""The numbers and figures of docs/real-dynamics.md: JSBSim against the kinematic fixed-wing.

Run on demand (not part of the test suite; about 5 minutes)::

    .venv/bin/python benchmarks/real_dynamics.py              # table, JSON, figures
    .venv/bin/python benchmarks/real_dynamics.py --no-figures

For calm air (``escort-c172``), an 8 m/s wind (``escort-c172-wind`` without turbulence) and
the wind with moderate turbulence (``escort-c172-wind``), it flies the four c172x on JSBSim
(recording JSBSim's true wind at each aircraft to measure the wind estimate) and the same
scenario with kinematic fixed-wing agents (:func:`coopgvf.scenario.environment.kinematic_twin`;
it has no turbulence, so its third row is its steady-wind run), and measures each run with
:func:`coopgvf.engine.flight_measures.flight_metrics` over the last 60 s. Then it times the whole
``coopgvf run escort-c172`` command (start-up, flight, results and figures), ``--repeat``
times, and reports the median real-time factor.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from coopgvf.engine.flight_measures import flight_metrics
from coopgvf.scenario import load_scenario
from coopgvf.scenario.environment import kinematic_twin
from coopgvf.scenario.runner import run, run_jsbsim

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "calm": ("escort-c172", []),
    "wind 8 m/s": ("escort-c172-wind", ["environment.turbulence=none"]),
    "wind 8 m/s + moderate turbulence": ("escort-c172-wind", []),
}


def _jsbsim(name, sets):
    winds = []
    result = run_jsbsim(load_scenario(name, sets),
                          recorder=lambda t, planes: winds.append([p.true_wind()
                                                                   for p in planes]))
    return result, flight_metrics(result, true_wind=np.array(winds))


def _kinematic(name, sets):
    twin = kinematic_twin(load_scenario(name, sets))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an infeasibility is reported in the table
        start = time.perf_counter()
        result = run(twin)
        wall = time.perf_counter() - start
    m = flight_metrics(result)
    m["feasible"] = bool(result.attrs.get("feasible"))
    m["wall_s"] = wall
    return result, m


def _command_rtf(repeat: int) -> list[float]:
    walls = []
    exe = Path(sys.executable).with_name("coopgvf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            subprocess.run([str(exe), "run", "escort-c172", "--out", f"{tmp}/out", "--quiet"],
                           check=True, cwd=tmp)
            walls.append(time.perf_counter() - start)
    return walls


def _figures(result, out: Path) -> None:
    from matplotlib.figure import Figure

    from coopgvf.outputs.figures.panels import plot_flight, plot_inertial, plot_path_errors

    out.mkdir(parents=True, exist_ok=True)
    fig = plot_flight(result)
    fig.set_size_inches(8, 8.5)
    fig.savefig(out / "real-escort-c172-flight.png", dpi=70)
    fig = Figure(figsize=(6.5, 5.5), layout="constrained")
    plot_inertial(result, fig.add_subplot(projection="3d"))
    fig.savefig(out / "real-escort-c172-trajectories.png", dpi=70)
    fig = Figure(figsize=(7, 3.5), layout="constrained")
    plot_path_errors(result, fig.add_subplot())
    fig.savefig(out / "real-escort-c172-path-errors.png", dpi=70)


def _row(label, m):
    reach = "never" if m["reach_s"] is None else f"{m['reach_s']:.0f} s"
    wind = (f"{m['wind_error_rms']:.2f} / {m['wind_error_max']:.2f}"
            if "wind_error_rms" in m else "-")
    return (f"| {label} | {m['path_error_max_m']:.1f} m ({m['path_error_max_pct']:.2f} %) | "
            f"{m['coordination_max']:.3f} ({m['coordination_max_pct_lap']:.3f} %) | {reach} | "
            f"{m['roll_rms_rad']:.3f} | {wind} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=str(ROOT / "benchmarks" / "real_dynamics.json"))
    args = parser.parse_args()
    table, data = [], {}
    for label, (name, sets) in CASES.items():
        start = time.perf_counter()
        result, m = _jsbsim(name, sets)
        m["wall_s"] = time.perf_counter() - start
        m["real_time_factor_flight"] = result.attrs["real_time_factor"]
        data[f"jsbsim, {label}"] = m
        table.append(_row(f"JSBSim, {label}", m))
        if label == "calm" and not args.no_figures:
            _figures(result, ROOT / "docs" / "figures")
        if "turbulence" not in label:
            _, k = _kinematic(name, sets)
            data[f"kinematic, {label}"] = k
            table.append(_row(f"kinematic, {label}", k) + ("" if k["feasible"] else
                                                            " (infeasible)"))
        print(table[-1], flush=True)
    walls = _command_rtf(args.repeat)
    data["command_wall_s"] = walls
    t_end = load_scenario("escort-c172").t_end
    data["command_real_time_factor_median"] = t_end / statistics.median(walls)
    data["machine"] = {"cpus": os.cpu_count(), "load_average": os.getloadavg()}
    Path(args.json).write_text(json.dumps(data, indent=1))
    print("| run | path error, last 60 s | coordination, last 60 s (% of a lap) | "
          "2 % reached | RMS roll (rad) | wind estimate error RMS / max (m/s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(table))
    print(f"coopgvf run escort-c172: {statistics.median(walls):.1f} s median of {walls} -> "
          f"{data['command_real_time_factor_median']:.1f}x real time; load {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
