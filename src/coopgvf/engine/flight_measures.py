"""How well a flight did: the numbers of docs/real-dynamics.md, from any run's result.

:func:`flight_metrics` works on every result with a closed path (JSBSim or kinematic), so
that both models are measured the same way; its numbers are
:func:`coopgvf.engine.summary.closed_path_measures`, which every run's ``summary.json`` holds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.result import SimulationResult
from coopgvf.engine.summary import closed_path_measures, path_size

__all__ = ["flight_metrics", "path_size"]


def flight_metrics(result: SimulationResult, *, window: float = 60.0, threshold: float = 0.02,
                   true_wind: NDArray[np.float64] | None = None) -> dict[str, Any]:
    """The metrics of one run: :func:`coopgvf.engine.summary.closed_path_measures` (the same
    numbers ``summary.json`` holds under ``closed_path``), and the error of the wind estimate.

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
        The keys of :func:`~coopgvf.engine.summary.closed_path_measures`, and
        ``wind_error_rms`` and ``wind_error_max`` (m/s, horizontal, when known).
    """
    out = closed_path_measures(result, window=window, threshold=threshold)
    if true_wind is not None and "wind_estimate" in result.extra:
        t = np.asarray(result.t)
        last = t >= t[-1] - window
        est = np.asarray(result.extra["wind_estimate"][1])[last, :, :2]
        err = np.linalg.norm(est - np.asarray(true_wind)[last, :, :2], axis=-1)
        out["wind_error_rms"] = float(math.sqrt(np.mean(err**2)))
        out["wind_error_max"] = float(err.max())
    return out
