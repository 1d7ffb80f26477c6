"""What ``summary.json`` holds: a run's numbers, bounded in size for any number of agents,
as strict JSON.

Every run gets the scalars (final errors, the time after which every path error stays below
1e-3, the smallest field norm, wall time, right-hand-side evaluations, the unit of ``theta``)
and the statistics over agents and edges (largest, median and mean of the final path errors
and of the absolute final coordination errors; the same of the agents' settling times).

A run on a closed path also gets ``closed_path``: :func:`closed_path_measures` over the last
quarter of the run (``window_s``), the errors at the path's own scale (path error in % of the
path's size, coordination in % of a lap, the time to 2 %, the RMS roll of aircraft).

The tables per agent or per edge (``final_path_error``, ``final_coordination_error``,
``max_abs.<series>``) list every agent and every edge of a run of at most
:data:`LIST_ALL_MAX` agents; a larger run lists the :data:`WORST` largest values of each,
largest first, and ``listed`` says so. The per-agent values of every run stay in
``results.nc``.

JSON has no infinity and no NaN: a value that is not a finite number (a run that blew up)
is written ``null``, and ``null_reasons`` names it with the value it had (:func:`strict`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "LIST_ALL_MAX",
    "REACH_FRACTION",
    "SETTLE_THRESHOLD",
    "WORST",
    "closed_path_measures",
    "path_size",
    "run_summary",
    "strict",
]

#: Runs of at most this many agents list every agent and edge in ``summary.json``.
LIST_ALL_MAX = 20
#: How many agents or edges a larger run lists (the largest values).
WORST = 10
#: Path error (m) below which an agent counts as settled.
SETTLE_THRESHOLD = 1e-3
#: On a closed path, ``reach_s`` is the time after which every path error stays below this
#: fraction of the path's size.
REACH_FRACTION = 0.02


def run_summary(result: SimulationResult) -> dict[str, Any]:
    """The content of ``summary.json`` for ``result`` (strict JSON values, bounded size)."""
    n_agents, n_edges = result.n_agents, len(result.edges)
    everything = n_agents <= LIST_ALL_MAX
    final_path = np.asarray(result.path_error[-1], dtype=float)
    final_coord = np.asarray(result.coordination_error[-1], dtype=float).reshape(-1)
    agents = [str(i + 1) for i in range(n_agents)]
    settle = result.settling_time(SETTLE_THRESHOLD)
    out: dict[str, Any] = {
        "name": result.name,
        "status": result.status,
        "message": result.message,
        "t_final": float(result.t[-1]),
        "n_agents": n_agents,
        "n_edges": n_edges,
        "dimension": result.dim,
        "listed": _listed(everything, n_agents, n_edges),
        "final_path_error": _table(agents, final_path, everything),
        "final_coordination_error": _table(list(result.edge_labels), final_coord, everything,
                                           by=np.abs(final_coord)),
        "max_final_path_error": _largest(final_path),
        "max_final_coordination_error": _largest(np.abs(final_coord)) if n_edges else 0.0,
        "final_path_error_stats": _stats(final_path),
        "final_coordination_error_stats": _stats(np.abs(final_coord)),
        "path_error_below_1e-3_after": settle,
        "settling_time_stats": _settling(result.t, result.path_error),
        "min_field_norm": _smallest(result.field_norm),
        "wall_time_s": float(result.wall_time),
        "rhs_evaluations": int(result.nfev),
        "method": result.method,
        "theta_unit": result.theta_unit,
        **_extra(result, agents, everything),
    }
    if _closed(result) and len(result.t):
        t = np.asarray(result.t, dtype=float)
        window = 0.25 * float(t[-1] - t[0])
        out["closed_path"] = {"window_s": window, **closed_path_measures(result, window=window)}
    return strict(out)


def _closed(result: SimulationResult) -> bool:
    period = getattr(result.path, "period", None)
    return period is not None and bool(np.isfinite(period)) and period > 0


def path_size(result: SimulationResult, samples: int = 721) -> float:
    """The path's size: its diameter (the largest distance between two of its points, m),
    from ``samples`` points over one period."""
    from coopgvf.errors import CoopGVFError

    if not _closed(result):
        raise CoopGVFError("the path's size needs a closed path with a known period")
    path = result.path
    pts = path.evaluate(np.linspace(0.0, float(path.period), samples))
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    return float(d.max())


def closed_path_measures(result: SimulationResult, *, window: float = 60.0,
                         threshold: float = REACH_FRACTION) -> dict[str, Any]:
    """How well a run on a closed path did, at the path's own scale (docs/real-dynamics.md).

    Parameters
    ----------
    result : SimulationResult
        A run on a closed path (a :class:`~coopgvf.errors.CoopGVFError` otherwise).
    window : float
        The largest errors and the roll's RMS are those of the last ``window`` seconds.
    threshold : float
        ``reach_s`` is the first time after which every path error stays below this
        fraction of the path's size.

    Returns
    -------
    dict
        ``size_m``, ``path_error_max_m``, ``path_error_max_pct``, ``coordination_max``
        (in ``theta``'s unit), ``coordination_max_pct_lap``, ``reach_s`` (None: never),
        ``roll_rms_rad`` (the roll's RMS over the window: ``extra["roll"]`` for JSBSim,
        ``roll_command`` for the kinematic model, whose roll is its command; None for a run
        without either, e.g. multirotors, rovers and the kinematic agents), and
        ``roll_rms_deg``, the same in degrees (what the tables of aircraft show).
    """
    t = np.asarray(result.t, dtype=float)
    last = t >= t[-1] - window
    size = path_size(result)
    pe = np.asarray(result.path_error, dtype=float)
    lap = float(result.path.period)
    ce = np.abs(np.asarray(result.coordination_error, dtype=float))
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
    return {
        "size_m": size,
        "path_error_max_m": float(pe[last].max()),
        "path_error_max_pct": float(100 * pe[last].max() / size),
        "coordination_max": float(ce[last].max()) if ce.size else 0.0,
        "coordination_max_pct_lap": float(100 * ce[last].max() / lap) if ce.size else 0.0,
        "reach_s": reach,
        "reach_fraction": threshold,
        "roll_rms_rad": float(np.sqrt(np.nanmean(roll**2))) if roll is not None else None,
        "roll_rms_deg": (float(np.degrees(np.sqrt(np.nanmean(roll**2))))
                         if roll is not None else None),
    }


def _listed(everything: bool, n_agents: int, n_edges: int) -> dict[str, Any]:
    if everything:
        return {"agents": n_agents, "edges": n_edges, "rule": "every agent and edge"}
    return {"agents": min(WORST, n_agents), "edges": min(WORST, n_edges),
            "rule": f"the {WORST} largest values, largest first (runs of more than "
                    f"{LIST_ALL_MAX} agents); every value is in results.nc"}


def _rank(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Values to rank by: a value that is not a number ranks as the largest (a blow-up)."""
    return np.where(np.isnan(values), np.inf, values)


def _table(labels: list[str], values: NDArray[np.float64], everything: bool,
           by: NDArray[np.float64] | None = None) -> dict[str, float]:
    """``{label: value}`` for every entry, or for the :data:`WORST` largest ``by``."""
    if everything or len(values) <= WORST:
        return {lab: float(v) for lab, v in zip(labels, values, strict=True)}
    key = _rank(values if by is None else by)
    top = np.argpartition(-key, WORST - 1)[:WORST]
    top = top[np.argsort(-key[top], kind="stable")]
    return {labels[i]: float(values[i]) for i in top}


def _largest(values: NDArray[np.float64]) -> float:
    """The largest value (NaN if any is NaN: then it is written null, with the reason)."""
    return float(np.max(values)) if values.size else 0.0


def _smallest(values: NDArray[np.float64]) -> float:
    return float(np.min(values)) if np.size(values) else 0.0


def _stats(values: NDArray[np.float64]) -> dict[str, float | None]:
    """Largest, median and mean (a value that is not a number makes all three ``null``)."""
    if values.size == 0:
        return {"max": None, "median": None, "mean": None}
    with np.errstate(invalid="ignore", over="ignore"):
        return {"max": _largest(values), "median": float(np.median(values)),
                "mean": float(np.mean(values))}


def _settling(t: NDArray[np.float64], path_error: NDArray[np.float64]) -> dict[str, Any]:
    """Statistics of the agents' settling times: the first output time after which the
    agent's path error stays below :data:`SETTLE_THRESHOLD` (agents that never settle are
    counted, not averaged)."""
    t = np.asarray(t, dtype=float)
    n_t = len(t)
    last = np.full(np.shape(path_error)[1], -1)  # last sample above, row by row
    for k in range(n_t):
        last[~(path_error[k] < SETTLE_THRESHOLD)] = k  # NaN counts as above
    settled = last < n_t - 1
    times = np.where(last >= 0, t[np.minimum(last + 1, n_t - 1)], t[0])[settled]
    stats = _stats(times) if times.size else {"max": None, "median": None, "mean": None}
    return {"threshold": SETTLE_THRESHOLD, "agents_settled": int(np.sum(settled)),
            "agents_not_settled": int(np.sum(~settled)), **stats}


def _extra(result: SimulationResult, agents: list[str], everything: bool) -> dict[str, Any]:
    """Feasibility flags and the largest magnitude of each extra series, per agent."""
    out: dict[str, Any] = {}
    for key in ("feasible", "infeasible_first", "vehicle_models", "separation", "min_distance",
                "min_clearance", "filter_changed_fraction", "filter_infeasible_fraction"):
        if key in result.attrs:
            out[key] = result.attrs[key]
    if "infeasibilities" in result.attrs:
        found = list(result.attrs["infeasibilities"] or [])
        out["infeasibilities"] = found if everything else found[:WORST]
        out["infeasibilities_total"] = len(found)
    if result.extra:
        peaks: dict[str, Any] = {}
        for name, (dims, arr, *_) in result.extra.items():
            if tuple(dims) != ("time", "agent"):
                continue
            peak = np.full(len(agents), np.nan)
            for row in np.asarray(arr, dtype=float):  # fmax: NaN only where never finite
                np.fmax(peak, np.abs(row), out=peak)
            # a series never finite for an agent has no peak (NaN: null, and ranks last)
            peaks[name] = _table(agents, peak, everything,
                                 by=np.where(np.isnan(peak), -np.inf, peak))
        out["max_abs"] = peaks
    return out


def strict(summary: dict[str, Any]) -> dict[str, Any]:
    """``summary`` with every float that is not finite replaced by ``None``, and
    ``null_reasons`` (``{"dotted.key": "inf"}``) naming them; JSON without extensions.

    Examples
    --------
    >>> strict({"a": 1.0, "b": {"c": float("inf")}, "d": [float("nan")]})
    {'a': 1.0, 'b': {'c': None}, 'd': [None], 'null_reasons': {'b.c': 'inf', 'd.0': 'nan'}}
    """
    reasons: dict[str, str] = {}

    def clean(value: Any, where: str) -> Any:
        if isinstance(value, dict):
            return {k: clean(v, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [clean(v, f"{where}.{i}") for i, v in enumerate(value)]
        if isinstance(value, float | np.floating) and not np.isfinite(value):
            reasons[where] = str(float(value))
            return None
        return value

    out = clean(summary, "")
    if reasons:
        out["null_reasons"] = reasons
    return out
