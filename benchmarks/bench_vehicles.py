"""Vehicle swarms on the two RK4 engines: numpy (the readable reference) against compiled.

Run on demand (not part of the test suite)::

    .venv/bin/python benchmarks/bench_vehicles.py             # N = 100 and 1000, 3 repeats
    .venv/bin/python benchmarks/bench_vehicles.py --n 100 --repeat 2

For each N, a swarm of unicycles (2-D: speed 0-4 m/s, turn rate up to 8 rad/s) on the ellipse
of paper-2d carried by its unicycle target, in a ring formation with k_c = 1, from random
starts; RK4 with step 0.01 s to t_end (5 s by default), at the default outputs of a run (a
sample every 0.1 s, and every vehicle series of ``result.extra``: headings, commands, demands,
the feasibility report). The two engines run one after the other, ``--repeat`` times, and the
medians of the wall times are reported side by side, for the whole ``simulate`` call and for
the integration alone (``simulate`` storing two samples only: ``output_interval = t_end``).
Both engines are warmed up first (imports, first calls). The compiled kernel runs in threads
from 100 agents (``COOPGVF_THREADS`` sets how many; on a machine whose cores are shared with
other work, a thread descheduled at one of the four barriers of each step stalls the others:
measure there with ``COOPGVF_THREADS=1``).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np

from coopgvf import Ellipse, Formation, GuidingField, Unicycle
from coopgvf.engine.simulate import simulate
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.model.vehicles import UnicycleModel


def swarm(n: int, seed: int = 0) -> VehicleSystem:
    """N unicycles on paper-2d's moving ellipse, ring formation, random starts."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n)
    radius = rng.uniform(1.5, 3.0, n)
    positions = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
    return VehicleSystem(
        GuidingField(Ellipse(2.0, 1.0), k=[1.0, 1.0], g=1.0),
        Unicycle([0.0, 0.0], np.pi / 4, 1.0, "0.5*sin(t)"),
        positions=positions, thetas=rng.uniform(0, 2 * np.pi, n),
        formation=Formation.ring(n), k_c=1.0,
        vehicles=UnicycleModel(v_min=0.0, v_max=4.0, turn_rate_max=8.0, k_psi=5.0),
    )


def timed(system, t_end: float, engine: str, interval: float) -> float:
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a random start may be infeasible for a while
        res = simulate(system, t_end, method="rk4", step=0.01, output_interval=interval,
                       engine=engine)
    wall = time.perf_counter() - start
    if not res.success:
        raise SystemExit(f"{engine}: {res.message}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=5.0)
    args = ap.parse_args()
    print(f"unicycle swarm, RK4 step 0.01 s, t_end = {args.t_end:g} s, medians of "
          f"{args.repeat} (seconds)")
    print(f"{'N':>6} {'outputs':>14} {'numpy':>9} {'compiled':>9} {'ratio':>7}")
    for engine in ("numpy", "compiled"):  # imports and first calls outside the timings
        timed(swarm(4), 0.1, engine, 0.1)
    for n in args.n:
        system = swarm(n)
        for label, interval in (("default (0.1 s)", 0.1), ("none", args.t_end)):
            walls: dict[str, list[float]] = {"numpy": [], "compiled": []}
            for _ in range(args.repeat):
                for engine in walls:
                    walls[engine].append(timed(system, args.t_end, engine, interval))
            a, b = (statistics.median(walls[e]) for e in ("numpy", "compiled"))
            print(f"{n:>6} {label:>14} {a:9.3f} {b:9.3f} {a / b:6.1f}x", flush=True)


if __name__ == "__main__":
    main()
