"""Sampling a path and the grids of points on which a slice of the field is evaluated."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.model.paths import AbstractPath, Circle  # noqa: F401  (Circle: the doctests use it)

__all__ = ["default_extent", "path_samples", "slice_points"]

_SAMPLES = 600


def path_samples(
    path: AbstractPath, theta: float = 0.0, n: int = _SAMPLES
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Parameters and points to draw a path: one period if closed, else ``theta +- 2 pi``.

    Returns
    -------
    thetas : ndarray, shape (n,)
    points : ndarray, shape (n, dim)

    Examples
    --------
    >>> t, p = path_samples(Circle(1.0), n=5)
    >>> np.round(t / np.pi, 12), p.shape
    (array([0. , 0.5, 1. , 1.5, 2. ]), (5, 2))
    """
    period = getattr(path, "period", None)
    if period is not None and np.isfinite(period) and period > 0:
        thetas = np.linspace(0.0, float(period), n)
    else:
        thetas = np.linspace(theta - 2 * np.pi, theta + 2 * np.pi, n)
    points = np.asarray(path.evaluate(thetas), dtype=float).reshape(n, -1)
    return thetas, points


def slice_points(
    path: AbstractPath, theta: ArrayLike, xs: NDArray[np.float64], ys: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Grid points ``(x, y[, f_z(theta)])``, shape ``np.shape(theta) + (ny, nx, dim)``."""
    theta = np.asarray(theta, dtype=float)
    gx, gy = np.meshgrid(xs, ys)
    shape = theta.shape + gx.shape
    cols = [np.broadcast_to(gx, shape), np.broadcast_to(gy, shape)]
    if path.dim == 3:
        fz = path.evaluate(theta)[..., 2]
        cols.append(np.broadcast_to(np.reshape(fz, theta.shape + (1, 1)), shape))
    return np.stack(cols, axis=-1)


def default_extent(points: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """The ``(xmin, xmax, ymin, ymax)`` around ``points`` (N, 2+), padded by 30 %."""
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    pad = 0.3 * max(float(np.max(hi - lo)), 1.0)
    return (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)
