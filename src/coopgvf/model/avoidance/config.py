"""The settings of the safety filter: :class:`Avoidance` and its :class:`Obstacle` s."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from coopgvf.errors import CoopGVFError

__all__ = ["LOOKAHEAD_FACTOR", "SENSING_FACTOR", "Avoidance", "Obstacle"]

#: The default sensing radius, in separations: neighbours farther away are ignored.
SENSING_FACTOR = 3.0
#: The default look-ahead of a unicycle's controlled point, in separations.
LOOKAHEAD_FACTOR = 0.25


def _positive(value: float, name: str) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise CoopGVFError(f"{name} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Obstacle:
    """A circle (2-D) or sphere (3-D) the agents keep out of.

    Parameters
    ----------
    center : sequence of float
        The centre, m: in ``{I}`` (``frame = "inertial"``) or in ``{P}`` (``"moving"``: it
        moves with the target).
    radius : float
        m, > 0. An agent keeps ``separation / 2`` from its surface.
    frame : {"inertial", "moving"}

    Examples
    --------
    >>> Obstacle((1.0, 2.0), 0.5).frame
    'inertial'
    """

    center: tuple[float, ...]
    radius: float
    frame: str = "inertial"

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in self.center)
        if not all(math.isfinite(v) for v in c):
            raise CoopGVFError(f"an obstacle's center must be finite, got {self.center!r}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", _positive(self.radius, "an obstacle's radius"))
        if self.frame not in ("inertial", "moving"):
            raise CoopGVFError(
                f"an obstacle's frame must be 'inertial' or 'moving', got {self.frame!r}")


@dataclass(frozen=True)
class Avoidance:
    """What the safety filter keeps: a least distance between agents and from obstacles.

    Parameters
    ----------
    separation : float
        m, > 0: the least distance between any two agents (``D``).
    gamma : float
        1/s, > 0: the barrier's class-K gain, ``dh/dt >= -gamma h``.
    sensing_radius : float, optional
        m, > separation: neighbours farther away are ignored (default
        :data:`SENSING_FACTOR` separations).
    obstacles : sequence of Obstacle
    lookahead : float, optional
        m, > 0: the distance ahead of a unicycle of the point the filter steers (default
        :data:`LOOKAHEAD_FACTOR` separations).

    Examples
    --------
    >>> av = Avoidance(0.4, 2.0)
    >>> av.sensing_radius, av.lookahead
    (1.2000000000000002, 0.1)
    """

    separation: float
    gamma: float
    sensing_radius: float | None = None
    obstacles: Sequence[Obstacle] = field(default_factory=tuple)
    lookahead: float | None = None

    def __post_init__(self) -> None:
        d = _positive(self.separation, "separation")
        object.__setattr__(self, "separation", d)
        object.__setattr__(self, "gamma", _positive(self.gamma, "gamma"))
        r = SENSING_FACTOR * d if self.sensing_radius is None else _positive(
            self.sensing_radius, "sensing_radius")
        if not r > d:
            raise CoopGVFError(
                f"sensing_radius must be larger than separation ({d:g} m), got {r:g} m")
        object.__setattr__(self, "sensing_radius", r)
        look = LOOKAHEAD_FACTOR * d if self.lookahead is None else _positive(
            self.lookahead, "lookahead")
        object.__setattr__(self, "lookahead", look)
        obs = tuple(self.obstacles)
        for o in obs:
            if not isinstance(o, Obstacle):
                raise CoopGVFError(f"obstacles must be Obstacle objects, got {type(o).__name__}")
        object.__setattr__(self, "obstacles", obs)

    def check_dim(self, dim: int) -> None:
        """Refuse obstacles whose centre is not of ``dim`` coordinates."""
        for k, o in enumerate(self.obstacles):
            if len(o.center) != dim:
                raise CoopGVFError(f"obstacle {k + 1}: center must have {dim} entries in a "
                                   f"{dim}-D problem, got {len(o.center)}")

    def obstacle_rows(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(centers (K, n), radii (K,), moving (K,) bool)`` in an ``n``-D problem."""
        c = np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, n)
        r = np.array([o.radius for o in self.obstacles], dtype=float)
        m = np.array([o.frame == "moving" for o in self.obstacles], dtype=bool)
        return c, r, m
