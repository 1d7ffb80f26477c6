"""What a run records from its result: the errors at given times and the settle times."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def _sample(t: np.ndarray, values: np.ndarray, times: Sequence[float]) -> list[float | None]:
    """``max |values|`` over columns at each time (interpolated; None after the run)."""
    out: list[float | None] = []
    for when in times:
        if values.shape[1] == 0:
            out.append(0.0 if when <= t[-1] + 1e-9 else None)
        elif len(t) == 0 or when > t[-1] + 1e-9 * max(1.0, abs(t[-1])):
            out.append(None)
        else:
            cols = [np.interp(when, t, values[:, j]) for j in range(values.shape[1])]
            out.append(_number_or_none(np.max(np.abs(cols))))
    return out


def _settle(t: np.ndarray, values: np.ndarray, threshold: float) -> float | None:
    """First stored time after which every ``|values|`` stays below ``threshold``."""
    if values.shape[1] == 0:
        return float(t[0])
    worst = np.max(np.abs(values), axis=1)
    above = np.nonzero(~(worst < threshold))[0]
    if len(above) == 0:
        return float(t[0])
    last = above[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def _number_or_none(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def fill_record(record, result, times, thresholds, fields) -> None:
    """Write into ``record`` what a sweep keeps of ``result`` (errors at ``times``, settle
    times below ``thresholds``, the summary ``fields``)."""
    t = np.asarray(result.t, dtype=float)
    coord = np.asarray(result.coordination_error, dtype=float).reshape(len(t), -1)
    path = np.asarray(result.path_error, dtype=float).reshape(len(t), -1)
    record["status"] = result.status
    failed = result.status == "failed"
    record["message"] = f"run failed: {result.message}" if failed else result.message
    record["t_final"] = float(t[-1])
    record["coordination_error"] = _sample(t, coord, times)
    record["path_error"] = _sample(t, path, times)
    if result.success:
        record["coordination_settle_time"] = [_settle(t, coord, h) for h in thresholds]
        record["path_settle_time"] = [_settle(t, path, h) for h in thresholds]
    summary = result.summary()
    record["summary"] = {f: _number_or_none(summary.get(f)) for f in fields}
