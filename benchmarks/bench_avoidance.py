"""Benchmark of the safety filter (issue 24): ring-2d with 10,000 agents, with ``[avoidance]``
(``separation`` set) against the same run without the section, side by side in one run.

Each repetition runs the two cases one after the other (interleaved, so that a change of the
machine's load hits both) in this process, on the compiled RK4 (the engine ring-2d picks), and
times

- ``integrate``: the compiled integration alone (:class:`coopgvf.engine.compiled_rk4.FastRK4`),
- ``simulate``: :func:`coopgvf.engine.simulate.simulate`, the integration and the result (with
  avoidance the result also gets its measures: least distances and the filter's status at every
  output sample, computed by the numpy reference).

It prints the medians and the ratio with/without as a Markdown table; the target is a ratio of
at most 2 for the integration. Run (as every measurement here, at low priority on a shared
machine): ``nice -n 10 .venv/bin/python benchmarks/bench_avoidance.py [--agents N]
[--t-end S] [--repeat R] [--separation D]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

from coopgvf.engine.compiled_rk4 import FastRK4
from coopgvf.engine.simulate import simulate
from coopgvf.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=10_000)
    ap.add_argument("--t-end", type=float, default=15.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--separation", type=float, default=0.01)
    args = ap.parse_args()
    sc = load_scenario("ring-2d", [f"ring.agents={args.agents}", f"t_end={args.t_end}",
                                   f"avoidance.separation={args.separation}"])
    with_av = sc.build_system()
    without = dataclasses.replace(with_av, avoidance=None)
    step = sc.solver.step
    every = round(sc.output_interval() / step)
    times: dict[str, list[float]] = {k: [] for k in ("int_with", "int_without", "sim_with",
                                                      "sim_without")}
    measures = {}
    for _ in range(args.repeat):
        for name, system in (("with", with_av), ("without", without)):
            t0 = time.perf_counter()
            FastRK4([system]).run(args.t_end, step, every)
            times[f"int_{name}"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            r = simulate(system, **sc.simulate_kwargs())
            times[f"sim_{name}"].append(time.perf_counter() - t0)
            if name == "with":
                measures = {k: r.attrs.get(k) for k in ("min_distance",
                                                        "filter_changed_fraction",
                                                        "filter_infeasible_fraction")}
    med = {k: statistics.median(v) for k, v in times.items()}
    load = os.getloadavg()
    print(f"ring-2d, {args.agents} agents, t_end = {args.t_end:g} s, step {step:g} s, "
          f"separation {args.separation:g} m, {args.repeat} repetitions, load average "
          f"{load[0]:.1f} {load[1]:.1f} {load[2]:.1f}, COOPGVF_THREADS="
          f"{os.environ.get('COOPGVF_THREADS', '(all cores)')}")
    print()
    print("| timed | without [avoidance] (s) | with (s) | ratio |")
    print("| --- | --- | --- | --- |")
    for key, label in (("int", "integration (FastRK4)"), ("sim", "simulate (and the result)")):
        a, b = med[f"{key}_without"], med[f"{key}_with"]
        print(f"| {label} | {a:.3g} | {b:.3g} | {b / a:.2f} |")
    print()
    print(f"with [avoidance]: least distance {measures['min_distance']:.4g} m, agent-samples "
          f"changed {100 * measures['filter_changed_fraction']:.3g} %, infeasible "
          f"{100 * measures['filter_infeasible_fraction']:.3g} %")
    print(f"every repetition (s): {times}")


if __name__ == "__main__":
    main()
