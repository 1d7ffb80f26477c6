"""The figure of a run with a safety filter (``[avoidance]``): distances and filter activity.

Two panels against time: the least distance between any two agents with the separation
(and, with obstacles, the least clearance from an obstacle's surface with ``separation / 2``),
and the share of agents whose command the filter changed (and found infeasible).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["has_separation", "plot_separation"]


def has_separation(result: SimulationResult) -> bool:
    """Whether ``result`` holds the measures of a safety filter."""
    return "min_distance" in result.extra and "avoidance_status" in result.extra


def plot_separation(result: SimulationResult) -> Figure:
    """Least distance (and clearance) and the filter's activity over time."""
    t = np.asarray(result.t, dtype=float)
    ex = {k: np.asarray(v[1], dtype=float) for k, v in result.extra.items()}
    sep = float(result.attrs.get("separation", np.nan))
    fig = Figure(figsize=(9.0, 5.6), layout="constrained")
    a1, a2 = fig.subplots(2, 1, sharex=True)
    a1.plot(t, ex["min_distance"], color="C0", label="least distance between agents")
    a1.axhline(sep, color="C0", ls="--", lw=0.9, label=f"separation {sep:g} m")
    if "min_clearance" in ex:
        a1.plot(t, ex["min_clearance"], color="C3", label="least clearance from an obstacle")
        a1.axhline(0.5 * sep, color="C3", ls="--", lw=0.9, label="separation / 2")
    a1.set_ylabel("m")
    a1.set_ylim(bottom=0.0)
    a1.grid(True, alpha=0.3)
    a1.legend(fontsize="small")
    a1.set_title("(e) separation kept by the safety filter")
    status = ex["avoidance_status"]
    seen = np.maximum(1, np.sum(status >= 0, axis=1))
    a2.plot(t, 100 * np.sum(status >= 1, axis=1) / seen, color="C1",
            label="commands changed by the filter")
    a2.plot(t, 100 * np.sum(status == 2, axis=1) / seen, color="C3", ls=":",
            label="infeasible (fallback)")
    a2.set_ylabel("% of agents")
    a2.set_xlabel("t (s)")
    a2.grid(True, alpha=0.3)
    a2.legend(fontsize="small")
    name = f"{result.name}: " if result.name else ""
    fig.suptitle(f"{name}collision avoidance")
    return fig
