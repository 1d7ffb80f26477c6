"""How well a flight did: the numbers of docs/real-dynamics.md, from any run's result.

:func:`flight_metrics` works on every result with a closed path (JSBSim or kinematic), so
that both models are measured the same way.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.result import SimulationResult
from coopgvf.errors import CoopGVFError

__all__ = ["flight_metrics", "path_size"]


def path_size(result: SimulationResult, samples: int = 721) -> float:
    """The path's size: its diameter (the largest distance between two of its points, m),
    from ``samples`` points over one period."""
    path = result.path
    if path is None or path.period is None:
        raise CoopGVFError("the path's size needs a closed path with a known period")
    pts = path.evaluate(np.linspace(0.0, float(path.period), samples))
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    return float(d.max())


def flight_metrics(result: SimulationResult, *, window: float = 60.0, threshold: float = 0.02,
                   true_wind: NDArray[np.float64] | None = None) -> dict[str, Any]:
    """The metrics of one run.

    Parameters
    ----------
    result : SimulationResult
        A run on a closed path.
    window : float
        The last ``window`` seconds are measured.
    threshold : float
        ``reach_s`` is the first time after which every path error stays below this
        fraction of the path's size.
    true_wind : ndarray, shape (n_t, N, 3), optional
        The simulator's wind at each aircraft and sample: with it, the error of the
        aircraft's own estimate (``extra["wind_estimate"]``) over the window.

    Returns
    -------
    dict
        ``size_m``, ``path_error_max_m``, ``path_error_max_pct``, ``coordination_max``
        (in ``theta``), ``coordination_max_pct_lap``, ``reach_s`` (None: never),
        ``roll_rms_rad`` (the roll's RMS over the window: ``extra["roll"]`` for JSBSim,
        ``roll_command`` for the kinematic model, whose roll is its command; None for a run
        without either, e.g. multirotors and rovers flown by ``coopgvf fly``),
        ``wind_error_rms`` and ``wind_error_max`` (m/s, horizontal, when known).
    """
    t = np.asarray(result.t)
    last = t >= t[-1] - window
    size = path_size(result)
    pe = result.path_error
    lap = float(result.path.period)
    ce = np.abs(result.coordination_error)
    ok = np.max(pe, axis=1) < threshold * size
    bad = np.nonzero(~ok)[0]
    if len(bad) == 0:
        reach = float(t[0])
    elif bad[-1] == len(t) - 1:
        reach = None
    else:
        reach = float(t[bad[-1] + 1])
    roll_key = next((k for k in ("roll", "roll_command") if k in result.extra), None)
    roll = np.asarray(result.extra[roll_key][1])[last] if roll_key else None
    if roll is not None and not np.any(np.isfinite(roll)):
        roll = None  # no roll at all (agents that do not bank): None, not nan and a warning
    out: dict[str, Any] = {
        "size_m": size,
        "path_error_max_m": float(pe[last].max()),
        "path_error_max_pct": float(100 * pe[last].max() / size),
        "coordination_max": float(ce[last].max()) if ce.size else 0.0,
        "coordination_max_pct_lap": float(100 * ce[last].max() / lap) if ce.size else 0.0,
        "reach_s": reach,
        "roll_rms_rad": float(math.sqrt(np.nanmean(roll**2))) if roll is not None else None,
    }
    if true_wind is not None and "wind_estimate" in result.extra:
        est = np.asarray(result.extra["wind_estimate"][1])[last, :, :2]
        err = np.linalg.norm(est - np.asarray(true_wind)[last, :, :2], axis=-1)
        out["wind_error_rms"] = float(math.sqrt(np.mean(err**2)))
        out["wind_error_max"] = float(err.max())
    return out
