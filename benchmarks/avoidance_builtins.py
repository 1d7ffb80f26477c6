"""The table of docs/avoidance.md: each built-in with [avoidance], with and without the filter.

For ``crossing-2d`` and ``obstacle-2d``, the run as shipped and the same run with the
``[avoidance]`` section removed: the least distance between agents, the least clearance from
the obstacles (measured in both runs), the share of agent-samples the filter changed and
found infeasible, the settling time (path errors of every agent below 1e-2 m from then on)
and the final largest path and coordination errors.

Run: ``nice -n 10 .venv/bin/python benchmarks/avoidance_builtins.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from coopgvf.engine.avoidance_measures import least_distances
from coopgvf.engine.simulate import simulate
from coopgvf.model.avoidance import obstacle_motion
from coopgvf.scenario import load_scenario


def _clearance(system, av, r) -> float:
    _, radii, _ = av.obstacle_rows(system.dim)
    if not len(radii):
        return float("nan")
    least = np.inf
    for k, t in enumerate(r.t):
        zeta = r.target_state[k]
        c, _ = obstacle_motion(av, system.transform, zeta,
                               system.kinematics.derivative(float(t), zeta), float(t))
        gap = np.linalg.norm(r.position[k][:, None] - c[None], axis=2) - radii[None]
        least = min(least, float(gap.min()))
    return least


def main() -> None:
    print("| built-in | filter | least distance (m) | least clearance (m) | changed (%) | "
          "infeasible (%) | settled (1e-2 m) after (s) | final path error (m) | "
          "final coordination error |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in ("crossing-2d", "obstacle-2d"):
        sc = load_scenario(name)
        av = sc.build_system().avoidance
        for keep in (True, False):
            system = sc.build_system()
            if not keep:
                system = dataclasses.replace(system, avoidance=None)
            r = simulate(system, **sc.simulate_kwargs())
            dist = min(least_distances(x) for x in r.position)
            clear = _clearance(system, av, r)
            settle = r.settling_time(1e-2)
            ce = r.coordination_error[-1]
            changed = r.attrs.get("filter_changed_fraction")
            infeasible = r.attrs.get("filter_infeasible_fraction")
            print(f"| {name} | {'on' if keep else 'off'} | {dist:.3f} | "
                  f"{'-' if np.isnan(clear) else f'{clear:.3f}'} | "
                  f"{'-' if changed is None else f'{100 * changed:.2g}'} | "
                  f"{'-' if infeasible is None else f'{100 * infeasible:.2g}'} | "
                  f"{'never' if settle is None else f'{settle:.3g}'} | "
                  f"{np.max(r.path_error[-1]):.2e} | "
                  f"{np.max(np.abs(ce)) if len(ce) else 0:.2e} |")


if __name__ == "__main__":
    main()
