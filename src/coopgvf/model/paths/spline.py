"""A smooth path through waypoints (cubic spline from scipy)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import PathError
from coopgvf.model.paths.base import AbstractPath, check_order

__all__ = ["SplinePath"]


class SplinePath(AbstractPath):
    """Cubic spline through waypoints, parametrised by cumulative chord length.

    ``theta`` is close to arc length, so the field's speed along the path is close to uniform
    (its unit, :attr:`theta_unit`, is metres).

    - ``closed=True``: a periodic spline (C2 everywhere) through the waypoints and back to the
      first one; ``period`` is the total chord length and ``theta`` may be any real number.
    - ``closed=False``: a natural spline (``f'' = 0`` at both ends) continued by straight lines
      beyond the first and last waypoints, so ``f`` is C2 on the whole real line with bounded
      ``f'`` and ``f''`` (the paper's Assumption 1).

    Parameters
    ----------
    waypoints : array_like, shape (m, n)
        At least 2 points (3 when closed), consecutive points distinct.
    closed : bool
        Whether the path closes on itself.

    Examples
    --------
    >>> sq = SplinePath([[1, 0], [0, 1], [-1, 0], [0, -1]], closed=True)
    >>> bool(np.allclose(sq.evaluate(0.0), [1, 0])), round(sq.period, 6)
    (True, 5.656854)
    """

    theta_unit = "m"

    def __init__(self, waypoints: ArrayLike, closed: bool = False):
        pts = np.asarray(waypoints, dtype=float)
        if pts.ndim != 2 or pts.shape[1] < 1:
            raise PathError(f"waypoints must be an (m, n) array, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise PathError("waypoints must be finite numbers")
        given = pts.shape[0]
        if closed and pts.shape[0] > 1 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]  # the closing point is implied
        need = 3 if closed else 2
        if pts.shape[0] < need:
            distinct = len(np.unique(pts, axis=0)) if pts.size else 0
            raise PathError(
                f"{'a closed' if closed else 'an open'} spline needs at least {need} distinct "
                f"waypoints, got {distinct} distinct of {given}"
            )
        self.waypoints = pts
        self.closed = bool(closed)
        self.dim = int(pts.shape[1])
        nodes = np.vstack([pts, pts[:1]]) if closed else pts
        seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
        if np.any(seg <= 1e-12):
            i = int(np.argmax(seg <= 1e-12))
            raise PathError(
                f"waypoints {i + 1} and {i + 2} coincide; consecutive points must differ"
            )
        from scipy.interpolate import CubicSpline  # here: importing it costs start-up time

        knots = np.concatenate([[0.0], np.cumsum(seg)])
        self._length = float(knots[-1])
        self._spline = CubicSpline(knots, nodes, bc_type="periodic" if closed else "natural")
        self.period = self._length if closed else None

    def derivative(self, theta: ArrayLike, order: int = 1) -> NDArray[np.float64]:
        order = check_order(order)
        theta = np.asarray(theta, dtype=float)
        if self.closed:
            return self._spline(np.mod(theta, self._length), order)
        inside = np.clip(theta, 0.0, self._length)
        if order >= 2:
            out = self._spline(inside, order)
            outside = (theta < 0.0) | (theta > self._length)
            return np.where(outside[..., None], 0.0, out)
        slope = self._spline(inside, 1)
        if order == 1:
            return slope
        return self._spline(inside) + slope * (theta - inside)[..., None]

    def evaluate(self, theta: ArrayLike) -> NDArray[np.float64]:
        return self.derivative(theta, 0)

    def __repr__(self) -> str:
        return f"SplinePath({len(self.waypoints)} waypoints, dim={self.dim}, closed={self.closed})"
