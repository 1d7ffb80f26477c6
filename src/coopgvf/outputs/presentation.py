"""What every output that shows a run shares: agent colours, path sampling, progress bars.

:mod:`coopgvf.outputs.figures.panels`, :mod:`coopgvf.outputs.animation`,
:mod:`coopgvf.outputs.view` and
:mod:`coopgvf.outputs.export` draw the same agents in the same colours and the same path, sampled
the
same way; the commands show their progress with the same kind of bar.

Examples
--------
>>> len(agent_colors(3)), len(agent_colors(12))  # tab10, then a sampled colormap
(3, 12)
>>> tuple(round(c, 3) for c in agent_colors(1)[0])  # tab10's first colour
(0.122, 0.467, 0.706)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    from rich.progress import Progress

    from coopgvf.engine.result import SimulationResult

__all__ = ["agent_colors", "heading_vectors", "path_inertial", "path_points", "progress_bar"]


def agent_colors(n_agents: int) -> list[Any]:
    """One distinct colour per agent (tab10, or a sampled colormap beyond ten agents)."""
    import matplotlib

    if n_agents <= 10:
        return list(matplotlib.colormaps["tab10"].colors[:n_agents])
    return list(matplotlib.colormaps["turbo"](np.linspace(0.05, 0.95, n_agents)))


def path_points(result: SimulationResult, samples: int) -> NDArray[np.float64] | None:
    """Points ``(samples, n)`` of the path in ``{P}``: one period if closed, else the range
    of ``theta`` the agents covered (None when the result carries no path, or no finite
    ``theta``). When the agents have not moved along the path yet, a stretch of ``theta``
    2 wide around them."""
    path = result.path
    if path is None:
        return None
    period = getattr(path, "period", None)
    if period is not None and np.isfinite(period) and period > 0:
        theta = np.linspace(0.0, float(period), samples)
    else:
        th = np.asarray(result.theta, dtype=float)
        th = th[np.isfinite(th)]
        if th.size == 0:
            return None
        lo, hi = float(th.min()), float(th.max())
        if hi - lo < 1e-9:  # nothing covered yet (one sample, agents at rest): show a stretch
            lo, hi = lo - 1.0, hi + 1.0
        theta = np.linspace(lo, hi, samples)
    return np.asarray(path.evaluate(theta), dtype=float).reshape(samples, -1)


def path_inertial(
    result: SimulationResult, points: NDArray | None, indices: NDArray[np.intp]
) -> NDArray | None:
    """The path ``points`` mapped into ``{I}`` at each sample of ``indices``:
    ``(len(indices), samples, n)``; NaN where the inverse transformation fails; None without
    a path or a transformation."""
    if points is None or result.transform is None:
        return None
    out = np.full((len(indices), *points.shape), np.nan)
    for j, k in enumerate(indices):
        try:
            out[j] = result.transform.inverse(points, result.target_state[k], float(result.t[k]))
        except (CoopGVFError, ArithmeticError, np.linalg.LinAlgError):
            continue
    return out


def heading_vectors(result: SimulationResult) -> NDArray[np.float64]:
    """Unit vectors ``(n_t, n)`` along the target's x axis in ``{I}`` (from its attitude)."""
    att = np.asarray(result.target_attitude, dtype=float)
    if result.dim == 2:
        psi = att[:, 0]
        return np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    roll, pitch, yaw = att[:, 0], att[:, 1], att[:, 2]
    del roll  # the body x axis of Rz(yaw) Ry(pitch) Rx(roll) does not depend on the roll
    return np.stack(
        [np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=-1
    )


def progress_bar(label: str, *texts: str, count: bool = False,
                 remaining: bool = False) -> Progress:
    """A rich progress bar on stderr that disappears when done (enter it with ``with``).

    Its columns: ``label``, the bar, ``done/total`` if ``count``, one text column per
    ``texts`` (rich format strings such as ``"t = {task.completed:.2f} s"``), the time
    elapsed, and the time remaining if ``remaining``.

    >>> bar = progress_bar("frames", count=True)
    >>> " ".join(type(c).__name__ for c in bar.columns)
    'TextColumn BarColumn MofNCompleteColumn TimeElapsedColumn'
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = [TextColumn(label), BarColumn(), *([MofNCompleteColumn()] if count else []),
               *(TextColumn(text) for text in texts), TimeElapsedColumn(),
               *([TimeRemainingColumn()] if remaining else [])]
    return Progress(*columns, console=Console(stderr=True), transient=True)
