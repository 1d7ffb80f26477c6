"""What a run with a safety filter measured: least distances, clearances and filter activity.

At every output sample: the least distance between any two agents (``min_distance``, a k-d
tree's nearest neighbours: exact and O(N log N)), the least clearance from an obstacle's
surface (``min_clearance``, ``|x - c| - r``) and each agent's filter status
(``avoidance_status``: 0 the field's command kept, 1 changed, 2 infeasible, the fallback);
the run's least values and the fractions of agent-samples changed and infeasible go to
``result.attrs`` (and so to summary.json), with the separation and the obstacles (``center``,
``radius``, ``frame``; results.nc only) the view draws. With the output interval equal to the
step these are every step of the integrator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance import obstacle_motion

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["least_distances", "record_avoidance"]


def least_distances(x: NDArray[np.float64]) -> float:
    """The least distance between two of the points ``x (N, n)`` (inf for one point)."""
    if len(x) < 2:
        return float("inf")
    d, _ = cKDTree(x).query(x, k=2)
    return float(np.min(d[:, 1]))


def record_avoidance(system, result: SimulationResult, y: NDArray[np.float64]) -> None:
    """Add the avoidance series and measures to ``result`` (see the module's notes)."""
    av = system.avoidance
    t = np.asarray(result.t, dtype=float)
    y = np.asarray(y, dtype=float).reshape(len(t), system.state_size)
    n = system.dim
    _, radii, _ = av.obstacle_rows(n)
    dist = np.full(len(t), np.nan)
    clear = np.full(len(t), np.nan)
    status = np.full((len(t), system.n_agents), -1, dtype=np.int64)
    for k in range(len(t)):
        if not np.all(np.isfinite(y[k])):
            continue
        zeta, x, _ = system.split(y[k])
        dist[k] = least_distances(x)
        try:
            if len(radii):
                zetadot = system.kinematics.derivative(float(t[k]), zeta)
                c, _ = obstacle_motion(av, system.transform, zeta, zetadot, float(t[k]))
                gap = np.sqrt(np.sum((x[:, None, :] - c[None]) ** 2, axis=2)) - radii[None]
                clear[k] = float(np.min(gap))
            status[k] = system.avoidance_status(float(t[k]), y[k])
        except CoopGVFError:
            continue
    result.extra["min_distance"] = (("time",), dist, {"units": "m"})
    if len(radii):
        result.extra["min_clearance"] = (("time",), clear, {"units": "m"})
    result.extra["avoidance_status"] = (("time", "agent"), status.astype(float),
                                        {"units": "1", "flag_meanings": "kept changed infeasible"})
    seen = status >= 0
    total = max(1, int(np.sum(seen)))
    result.attrs["separation"] = av.separation
    # the obstacles' geometry, for the view (JSON text in results.nc; not in summary.json)
    result.attrs["obstacles"] = [{"center": list(o.center), "radius": o.radius,
                                  "frame": o.frame} for o in av.obstacles]
    result.attrs["min_distance"] = float(np.nanmin(dist)) if np.any(np.isfinite(dist)) else None
    result.attrs["min_clearance"] = (float(np.nanmin(clear)) if np.any(np.isfinite(clear))
                                     else None)
    result.attrs["filter_changed_fraction"] = float(np.sum(status >= 1)) / total
    result.attrs["filter_infeasible_fraction"] = float(np.sum(status == 2)) / total
