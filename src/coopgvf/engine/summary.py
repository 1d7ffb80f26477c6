"""What ``summary.json`` holds: a run's numbers, bounded in size for any number of agents,
as strict JSON.

Every run gets the scalars (final errors, the time after which every path error stays below
1e-3, the smallest field norm, wall time, right-hand-side evaluations) and the statistics
over agents and edges (largest, median and mean of the final path errors and of the absolute
final coordination errors; the same of the agents' settling times).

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

__all__ = ["LIST_ALL_MAX", "SETTLE_THRESHOLD", "WORST", "run_summary", "strict"]

#: Runs of at most this many agents list every agent and edge in ``summary.json``.
LIST_ALL_MAX = 20
#: How many agents or edges a larger run lists (the largest values).
WORST = 10
#: Path error (m) below which an agent counts as settled.
SETTLE_THRESHOLD = 1e-3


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
        **_extra(result, agents, everything),
    }
    return strict(out)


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
    for key in ("feasible", "infeasible_first", "vehicle_models"):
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
