"""The ordinary (2-D, non-extended) guiding vector field of a planar path and its zeros.

Yao et al.'s field ``chi = E grad(phi) - k phi grad(phi)`` of a path ``phi(x, y) = 0``, the
implicit forms of a circle and a lemniscate, and the singular points where ``chi`` vanishes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.studies.portraits.checks import (
    PortraitError,
    check_extent,
    check_point,
    check_positive,
)

__all__ = [
    "find_singular_points",
    "implicit_circle",
    "implicit_lemniscate",
    "ordinary_field",
    "ordinary_field_circle",
    "singular_points_circle",
]

_E = np.array([[0.0, -1.0], [1.0, 0.0]])


def ordinary_field(
    phi: Callable[[Any, Any], ArrayLike],
    grad_phi: Callable[[Any, Any], tuple[ArrayLike, ArrayLike]],
    x: ArrayLike,
    y: ArrayLike,
    k: float = 1.0,
) -> NDArray[np.float64]:
    """Yao et al.'s ordinary guiding vector field ``chi = E grad(phi) - k phi grad(phi)``.

    Parameters
    ----------
    phi : callable
        ``phi(x, y)``: the implicit function whose zero set is the path (vectorised).
    grad_phi : callable
        ``grad_phi(x, y) -> (dphi/dx, dphi/dy)`` (vectorised).
    x, y : array_like
        Points at which to evaluate (broadcast together).
    k : float
        Gain ``k > 0`` of the convergence term.

    Returns
    -------
    ndarray, shape ``broadcast(x, y).shape + (2,)``
        ``chi`` at every point; ``E = [[0, -1], [1, 0]]`` turns ``grad(phi)`` counter-clockwise.

    Raises
    ------
    PortraitError
        If ``k`` is not a finite number ``> 0``.

    Examples
    --------
    >>> phi, grad = implicit_circle(2.0)
    >>> ordinary_field(phi, grad, 0.0, 2.0, k=1.0)   # on the circle: the tangent E grad(phi)
    array([-4.,  0.])
    """
    k = check_positive(k, "k")
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    p = np.asarray(phi(x, y), dtype=float)
    gx, gy = (np.asarray(g, dtype=float) for g in grad_phi(x, y))
    grad = np.stack(np.broadcast_arrays(gx, gy), axis=-1)
    return grad @ _E.T - k * p[..., None] * grad


def implicit_circle(
    radius: float, center: Sequence[float] = (0.0, 0.0)
) -> tuple[Callable[[Any, Any], NDArray[np.float64]], Callable[[Any, Any], tuple[Any, Any]]]:
    """``phi = (x - c_x)^2 + (y - c_y)^2 - r^2`` and its gradient, for :func:`ordinary_field`.

    Examples
    --------
    >>> phi, grad = implicit_circle(1.0)
    >>> float(phi(1.0, 0.0)), [float(v) for v in grad(1.0, 0.0)]
    (0.0, [2.0, 0.0])
    """
    r = check_positive(radius, "radius")
    cx, cy = check_point(center, "center")

    def phi(x, y):
        return (np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2 - r**2

    def grad(x, y):
        return 2.0 * (np.asarray(x) - cx), 2.0 * (np.asarray(y) - cy)

    return phi, grad


def implicit_lemniscate(
    a: float = 1.0, b: float = 1.0
) -> tuple[Callable[[Any, Any], NDArray[np.float64]], Callable[[Any, Any], tuple[Any, Any]]]:
    """Implicit form of :class:`~coopgvf.model.paths.Lemniscate` ``(a cos t, b sin t cos t)``.

    ``phi = (y/b)^2 - (x/a)^2 + (x/a)^4``, whose critical points (the singular points of the
    ordinary field) are the crossing ``(0, 0)`` and the lobe centres ``(+-a/sqrt(2), 0)``.

    Examples
    --------
    >>> phi, grad = implicit_lemniscate(2.0, 2.0)
    >>> from coopgvf.model.paths import Lemniscate
    >>> x, y = Lemniscate(2.0, 2.0).evaluate(np.linspace(0, 6, 7)).T
    >>> bool(np.allclose(phi(x, y), 0.0))
    True
    """
    a, b = check_positive(a, "a"), check_positive(b, "b")

    def phi(x, y):
        u, v = np.asarray(x) / a, np.asarray(y) / b
        return v**2 - u**2 + u**4

    def grad(x, y):
        u, v = np.asarray(x) / a, np.asarray(y) / b
        return (-2.0 * u + 4.0 * u**3) / a, 2.0 * v / b

    return phi, grad


def ordinary_field_circle(
    x: ArrayLike, y: ArrayLike, radius: float = 1.0, k: float = 1.0,
    *, center: Sequence[float] = (0.0, 0.0),
) -> NDArray[np.float64]:
    """The ordinary guiding vector field of a circle (``phi = |X - c|^2 - r^2``).

    ``chi = 2 E (X - c) - 2 k phi (X - c)``, which vanishes only at the centre ``c``.

    Parameters
    ----------
    x, y : array_like
        Points (broadcast together).
    radius : float
        Radius ``r > 0``.
    k : float
        Gain ``k > 0``.
    center : (float, float)
        Centre ``c`` of the circle.

    Returns
    -------
    ndarray, shape ``broadcast(x, y).shape + (2,)``

    Examples
    --------
    >>> ordinary_field_circle(0.0, 1.0, radius=1.0, k=1.0)   # counter-clockwise on the circle
    array([-2.,  0.])
    """
    phi, grad = implicit_circle(radius, center)
    return ordinary_field(phi, grad, x, y, k)


def singular_points_circle(
    radius: float = 1.0, k: float = 1.0, *, center: Sequence[float] = (0.0, 0.0)
) -> NDArray[np.float64]:
    """The singular points of :func:`ordinary_field_circle`: the centre alone, shape ``(1, 2)``.

    ``|chi|^2 = |grad phi|^2 (1 + k^2 phi^2)`` and ``grad phi = 2 (X - c)``, so ``chi = 0``
    exactly at ``X = c``, for every radius and gain.

    Examples
    --------
    >>> singular_points_circle(2.0, center=(1.0, -1.0))
    array([[ 1., -1.]])
    """
    check_positive(radius, "radius")
    check_positive(k, "k")
    return np.array([check_point(center, "center")])


def find_singular_points(
    phi: Callable[[Any, Any], ArrayLike],
    grad_phi: Callable[[Any, Any], tuple[ArrayLike, ArrayLike]],
    extent: Sequence[float],
    k: float = 1.0,
    *,
    resolution: int = 101,
    tol: float = 1e-9,
) -> NDArray[np.float64]:
    """Zeros of the ordinary field in a rectangle, found numerically.

    ``|chi|`` is evaluated on a ``resolution x resolution`` grid; each local minimum of the
    grid is refined with :func:`scipy.optimize.root` on ``chi(x, y) = 0``; converged roots
    inside ``extent`` with ``|chi| < tol`` are kept, merged when closer than a tenth of a grid
    step.

    Parameters
    ----------
    phi, grad_phi : callable
        As for :func:`ordinary_field`.
    extent : (xmin, xmax, ymin, ymax)
        The rectangle searched.
    k : float
        Gain of the field (the zeros do not depend on it, but the refinement uses the field).
    resolution : int
        Grid points per side (>= 5).
    tol : float
        Largest ``|chi|`` accepted at a root.

    Returns
    -------
    ndarray, shape (m, 2)
        The singular points, sorted by ``x`` then ``y`` (``m = 0`` when there are none).

    Examples
    --------
    >>> phi, grad = implicit_circle(1.0, center=(0.5, 0.25))
    >>> np.round(find_singular_points(phi, grad, (-2, 2, -2, 2)), 9) + 0.0
    array([[0.5 , 0.25]])
    """
    from scipy.ndimage import minimum_filter
    from scipy.optimize import root

    x0, x1, y0, y1 = check_extent(extent)
    resolution = int(resolution)
    if resolution < 5:
        raise PortraitError(f"resolution must be an integer >= 5, got {resolution!r}")
    xs, ys = np.linspace(x0, x1, resolution), np.linspace(y0, y1, resolution)
    gx, gy = np.meshgrid(xs, ys)
    mag = np.linalg.norm(ordinary_field(phi, grad_phi, gx, gy, k), axis=-1)
    minima = np.argwhere(minimum_filter(mag, size=3, mode="nearest") == mag)
    step = min((x1 - x0), (y1 - y0)) / (resolution - 1)

    def residual(z):
        return ordinary_field(phi, grad_phi, z[0], z[1], k)

    found: list[NDArray[np.float64]] = []
    for i, j in minima:
        sol = root(residual, np.array([gx[i, j], gy[i, j]]), method="hybr")
        z = np.asarray(sol.x, dtype=float)
        if not (sol.success and np.all(np.isfinite(z))):
            continue
        if not (x0 <= z[0] <= x1 and y0 <= z[1] <= y1):
            continue
        if np.linalg.norm(residual(z)) >= tol:
            continue
        if any(np.linalg.norm(z - p) < 0.1 * step for p in found):
            continue
        found.append(z)
    if not found:
        return np.zeros((0, 2))
    out = np.array(found)
    return out[np.lexsort((out[:, 1], out[:, 0]))]
