"""Figures for any number of agents: which agents a legend names, and a swarm's spread.

A legend names at most :data:`LEGEND_NAMED` agents (or edges): the worst ones, by their final
error, and one more entry counts the others. Up to :data:`SWARM_THRESHOLD` agents (or edges) a
panel draws one line each; above it, a time series is drawn as its spread over the swarm (the
median, the 10-90 % band and the min-max band) with the worst :data:`LEGEND_NAMED` as lines of
their own (in tab10's colours, :func:`named_colors`), and a trajectory panel draws the worst
ones and at most :data:`SWARM_TRAJECTORIES` others, thin and grey (every agent's position
still appears as a marker).

Examples
--------
>>> import numpy as np
>>> worst(np.array([0.1, np.nan, 3.0, 0.2]), 2).tolist()  # NaN (a blow-up) ranks first
[1, 2]
>>> sample_others(10, [3, 7], 4).tolist()
[0, 2, 6, 9]
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from numpy.typing import NDArray

__all__ = [
    "LEGEND_NAMED",
    "SWARM_THRESHOLD",
    "SWARM_TRAJECTORIES",
    "draw_series",
    "draw_trajectories",
    "named_colors",
    "others_handle",
    "sample_others",
    "worst",
]

#: Up to this many agents (or edges) a panel draws one line each; above it, the swarm's spread.
SWARM_THRESHOLD = 12
#: The most agents (or edges) a legend names: the worst ones; one more entry counts the rest.
LEGEND_NAMED = 6
#: Besides the worst agents, a swarm's trajectory panel draws at most this many others.
SWARM_TRAJECTORIES = 40

_OTHERS_COLOR = "0.6"


def worst(values: NDArray[np.float64], k: int) -> NDArray[np.intp]:
    """Indices of the ``k`` largest ``values``, largest first (NaN counts as the largest)."""
    values = np.asarray(values, dtype=float).reshape(-1)
    k = min(int(k), values.size)
    if k <= 0:
        return np.zeros(0, dtype=np.intp)
    key = np.where(np.isnan(values), np.inf, values)
    top = np.argpartition(-key, k - 1)[:k]
    return top[np.argsort(-key[top], kind="stable")].astype(np.intp)


def sample_others(n: int, named: Sequence[int], most: int) -> NDArray[np.intp]:
    """At most ``most`` indices of ``range(n)`` outside ``named``, spread evenly."""
    rest = np.setdiff1d(np.arange(n), np.asarray(named, dtype=np.intp))
    if rest.size <= most:
        return rest.astype(np.intp)
    return rest[np.round(np.linspace(0, rest.size - 1, most)).astype(np.intp)]


def named_colors(k: int) -> list[Any]:
    """The colours of the worst ``k`` agents (or edges) of a swarm, worst first: tab10's,
    distinct from one another (a swarm's own colours, sampled from a colour map, are not)."""
    import matplotlib

    return list(matplotlib.colormaps["tab10"].colors[:k])


def others_handle(count: int, noun: str, *, drawn: int | None = None) -> Line2D:
    """A legend entry for the ``count`` agents (or edges) the legend does not name."""
    plural = noun if count == 1 else f"{noun}s"
    label = f"{count} other {plural}"
    if drawn is not None and drawn < count:
        label += f" ({drawn} drawn)"
    return Line2D([], [], color=_OTHERS_COLOR, lw=0.8, label=label)


def _drawing_order(n: int, named: NDArray[np.intp]) -> list[int]:
    """Every column once: the unnamed ones first, then the named ones, worst first (the
    legend lists them in this order; when all are named, they keep their own order)."""
    if len(named) == n:
        return list(range(n))
    rest = sorted(set(range(n)) - set(named.tolist()))
    return [*rest, *named.tolist()]


def draw_series(ax: Axes, t: NDArray[np.float64], values: NDArray[np.float64],
                labels: Sequence[str], colors: Sequence[Any], rank: NDArray[np.float64], *,
                marker: str = "", floor: float | None = None) -> list[Any]:
    """Draw ``values (n_t, n)`` against ``t``: a line per column, or the spread of a swarm.

    Up to :data:`SWARM_THRESHOLD` columns, one line each in its colour, labelled only for the
    :data:`LEGEND_NAMED` worst by ``rank``. Above it, the median (black), the 10-90 % and
    min-max bands over the columns, and the worst :data:`LEGEND_NAMED` as lines. Values below
    ``floor`` are drawn at it. Returns the extra legend handles (the count of the others).
    """
    values = np.asarray(values, dtype=float)
    if floor is not None:
        values = np.maximum(values, floor)
    n = values.shape[1]
    named = worst(rank, LEGEND_NAMED) if n > LEGEND_NAMED else np.arange(n)
    named_set = set(named.tolist())
    noun = labels[0].split(" ")[0] if labels else "agent"
    if n <= SWARM_THRESHOLD:
        for i in _drawing_order(n, named):
            ax.plot(t, values[:, i], color=colors[i], lw=1.4, marker=marker,
                    label=labels[i] if i in named_set else "_nolegend_")
        return [others_handle(n - len(named), noun)] if n > len(named) else []
    with warnings.catch_warnings():  # an all-NaN sample (a failed run) is drawn as a gap
        warnings.simplefilter("ignore", RuntimeWarning)
        lo, p10, med, p90, hi = np.nanpercentile(values, [0, 10, 50, 90, 100], axis=1)
    ax.fill_between(t, lo, hi, color="0.85", lw=0, label=f"min-max over {n} {noun}s")
    ax.fill_between(t, p10, p90, color="0.65", lw=0, label="10-90 %")
    ax.plot(t, med, color="k", lw=1.2, marker=marker, label="median")
    for i, color in zip(named, named_colors(len(named)), strict=True):
        ax.plot(t, values[:, i], color=color, lw=1.0, marker=marker, label=labels[i])
    return []


def draw_trajectories(ax: Axes, tracks: NDArray[np.float64], colors: Sequence[Any],
                      rank: NDArray[np.float64], *, lw: float = 1.4,
                      alpha: float = 1.0) -> tuple[NDArray[np.intp], list[Any]]:
    """Draw the trajectories ``tracks (n_t, n, dim)``, one per agent or a swarm's sample.

    Returns the agents drawn in colour and labelled (all up to :data:`LEGEND_NAMED`, else the
    worst by ``rank``) and the extra legend handles. Up to :data:`SWARM_THRESHOLD` agents
    every trajectory is drawn in its colour; above it, only the named ones are, and at most
    :data:`SWARM_TRAJECTORIES` others in thin grey (one collection).
    """
    n, dim = tracks.shape[1], tracks.shape[2]
    named = worst(rank, LEGEND_NAMED) if n > LEGEND_NAMED else np.arange(n)
    named_set = set(named.tolist())
    if n <= SWARM_THRESHOLD:
        for i in _drawing_order(n, named):
            ax.plot(*(tracks[:, i, j] for j in range(dim)), color=colors[i], lw=lw,
                    alpha=alpha, label=f"agent {i + 1}" if i in named_set else "_nolegend_")
        extra = [others_handle(n - len(named), "agent")] if n > len(named) else []
        return named, extra
    others = sample_others(n, named, SWARM_TRAJECTORIES)
    segments = np.moveaxis(tracks[:, others, :], 1, 0)  # (k, n_t, dim)
    if dim == 3:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection

        ax.add_collection3d(Line3DCollection(list(segments), colors=_OTHERS_COLOR, lw=0.5))
    else:
        ax.add_collection(LineCollection(list(segments), colors=_OTHERS_COLOR, lw=0.5))
        ax.autoscale_view()
    for i, color in zip(named, named_colors(len(named)), strict=True):
        ax.plot(*(tracks[:, i, j] for j in range(dim)), color=color, lw=lw, alpha=alpha,
                label=f"agent {i + 1}")
    return named, [others_handle(n - len(named), "agent", drawn=len(others))]
