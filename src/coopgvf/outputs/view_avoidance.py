"""What the view draws of a run with ``[avoidance]``: the separation and the obstacles.

A run with a safety filter stores the least distance between any two agents over time
(``min_distance`` in results.nc, and ``min_clearance`` from the obstacles' surfaces when there
are obstacles), the separation and the obstacles (``result.attrs``: ``separation`` and
``obstacles``, each ``{"center", "radius", "frame"}``; :mod:`coopgvf.engine.avoidance_measures`).
:func:`has_avoidance` says whether a result has them; :func:`obstacle_loops` gives each
obstacle's outline (a circle in 2-D, three great circles of the sphere in 3-D) in the frame it
is fixed in, which :func:`coopgvf.outputs.view_figure.view_figure` draws in ``{I}`` and, for
the ``"moving"`` ones, in ``{P}`` too (and carried into ``{I}`` at every frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coopgvf.outputs.animation import AnimationError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["OUTLINE_SAMPLES", "ObstacleLoops", "has_avoidance", "obstacle_loops"]

#: Points along each circle of an obstacle's outline.
OUTLINE_SAMPLES = 64


def has_avoidance(result: SimulationResult) -> bool:
    """Whether ``result`` is a run with ``[avoidance]`` (its least distance and separation)."""
    return "min_distance" in result.extra and "separation" in result.attrs


@dataclass(frozen=True)
class ObstacleLoops:
    """One obstacle's outline: closed loops ``(OUTLINE_SAMPLES, n)`` in its own frame."""

    number: int
    radius: float
    moving: bool
    loops: tuple[NDArray[np.float64], ...]


def obstacle_loops(result: SimulationResult) -> list[ObstacleLoops]:
    """The outlines of the obstacles stored with ``result`` (none without ``[avoidance]``).

    Raises
    ------
    AnimationError
        When a stored obstacle is malformed (a results.nc from elsewhere): the one line names
        the obstacle and what is wrong.
    """
    dim = result.dim
    found = result.attrs.get("obstacles") if has_avoidance(result) else None
    if not found:
        return []
    if not isinstance(found, list):
        raise AnimationError(f"results.nc: obstacles must be a list, got {type(found).__name__}")
    s = np.linspace(0.0, 2.0 * math.pi, OUTLINE_SAMPLES)
    ring = np.stack([np.cos(s), np.sin(s)], axis=1)
    out = []
    for k, o in enumerate(found, start=1):
        try:
            c = np.asarray(o["center"], dtype=float).reshape(-1)
            r = float(o["radius"])
            frame = o["frame"]
        except (TypeError, KeyError, ValueError):
            raise AnimationError(
                f"results.nc: obstacle {k} must have a center, a radius and a frame, got "
                f"{o!r}") from None
        if c.shape != (dim,) or not np.all(np.isfinite(c)) or not (math.isfinite(r) and r > 0):
            raise AnimationError(
                f"results.nc: obstacle {k} needs a finite center of {dim} entries and a radius "
                f"> 0, got center {o['center']!r}, radius {o['radius']!r}")
        if frame not in ("inertial", "moving"):
            raise AnimationError(
                f"results.nc: obstacle {k}'s frame must be 'inertial' or 'moving', got {frame!r}")
        if dim == 2:
            loops = (c + r * ring,)
        else:
            loops = tuple(c + r * np.insert(ring, a, 0.0, axis=1) for a in (2, 1, 0))
        out.append(ObstacleLoops(k, r, frame == "moving", loops))
    return out
