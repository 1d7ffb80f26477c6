"""Field portraits: the ordinary guiding vector field of a planar path against the non-singular one.

This is the paper's Fig. 1 ("a planar curve homologous to a circle could be homologous to a line
in 3-D after stretching") made computable, plus slices of the non-singular field of any path.

The *ordinary* (2-D, non-extended) guiding vector field of a planar path given implicitly by
``phi(x, y) = 0`` is Yao et al.'s field (the paper's eq. "yao vector field" with ``n = 2``)::

    chi = E grad(phi) - k phi grad(phi),    E = [[0, -1], [1, 0]]

Because ``E grad(phi)`` is orthogonal to ``grad(phi)`` and as long, ``|chi|^2 = |grad phi|^2
(1 + k^2 phi^2)``: ``chi`` vanishes exactly at the critical points of ``phi``. For a circle,
``phi = |X - c|^2 - r^2`` and the centre ``c`` is such a *singular point*; every closed planar
path has at least one.

The *non-singular* field (math.md section 3, :class:`coopgvf.field.GuidingField`) lives in
``(P X, theta)`` and never vanishes. At a fixed ``theta`` its norm over all positions is
bounded below by :func:`min_norm_bound`.

Like :mod:`coopgvf.plots`, this module uses matplotlib's object API only (no
:mod:`matplotlib.pyplot`): figures are plain :class:`matplotlib.figure.Figure` objects; pass
axes of your own to draw elsewhere.

Examples
--------
>>> import numpy as np
>>> np.round(ordinary_field_circle(0.0, 0.0, radius=1.0, k=1.0), 12) + 0.0  # the centre
array([0., 0.])
>>> np.round(ordinary_field_circle(1.0, 0.0, radius=1.0, k=1.0), 12) + 0.0  # on the circle
array([0., 2.])
>>> from coopgvf.field import GuidingField
>>> from coopgvf.paths import Circle
>>> round(float(min_norm_bound(GuidingField(Circle(1.0)), 0.0)), 12)  # sqrt(1 + r^2)
1.414213562373
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colors as mcolors
from matplotlib.axes import Axes
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.field import GuidingField
from coopgvf.io import atomic_write
from coopgvf.paths import AbstractPath, Circle, Ellipse, Lemniscate, Trefoil

__all__ = [
    "DPI",
    "PATH_COLOR",
    "PATH_KINDS",
    "PortraitError",
    "cli_main",
    "field_portrait",
    "find_singular_points",
    "implicit_circle",
    "implicit_lemniscate",
    "min_norm_bound",
    "min_norm_point",
    "ordinary_field",
    "ordinary_field_circle",
    "path_samples",
    "plot_field_slice",
    "plot_figure1",
    "plot_norm_along_theta",
    "save_portrait",
    "singular_points_circle",
]

#: Resolution of the figures :func:`field_portrait` makes and :func:`save_portrait` writes.
DPI = 150

#: Colour of the desired path in every portrait (absent from the ``viridis`` shading).
PATH_COLOR = "tab:red"

#: Path kinds ``coopgvf field`` draws with default parameters, and their ``--set`` keys.
PATH_KINDS: dict[str, dict[str, float]] = {
    "circle": {"radius": 1.0},
    "ellipse": {"a": 2.0, "b": 1.0},
    "lemniscate": {"a": 2.0, "b": 2.0},
    "trefoil": {"scale": 1.0},
}

_FIELD_KEYS = {"k": 1.0, "g": 1.0}
_FIGURE1_SOURCES = ("circle", "figure1")
_E = np.array([[0.0, -1.0], [1.0, 0.0]])
_NORM_CMAP = "viridis"
_SAMPLES = 600
_SLICE_GRID = 121
_BOUND_GRID = 61


class PortraitError(CoopGVFError):
    """A field portrait was asked for with an unknown source, a bad value or a bad file name."""


# -- the ordinary (2-D) field ---------------------------------------------------------------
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
    k = _positive(k, "k")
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
    r = _positive(radius, "radius")
    cx, cy = _point(center, "center")

    def phi(x, y):
        return (np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2 - r**2

    def grad(x, y):
        return 2.0 * (np.asarray(x) - cx), 2.0 * (np.asarray(y) - cy)

    return phi, grad


def implicit_lemniscate(
    a: float = 1.0, b: float = 1.0
) -> tuple[Callable[[Any, Any], NDArray[np.float64]], Callable[[Any, Any], tuple[Any, Any]]]:
    """Implicit form of :class:`~coopgvf.paths.Lemniscate` ``(a cos t, b sin t cos t)``.

    ``phi = (y/b)^2 - (x/a)^2 + (x/a)^4``, whose critical points (the singular points of the
    ordinary field) are the crossing ``(0, 0)`` and the lobe centres ``(+-a/sqrt(2), 0)``.

    Examples
    --------
    >>> phi, grad = implicit_lemniscate(2.0, 2.0)
    >>> from coopgvf.paths import Lemniscate
    >>> x, y = Lemniscate(2.0, 2.0).evaluate(np.linspace(0, 6, 7)).T
    >>> bool(np.allclose(phi(x, y), 0.0))
    True
    """
    a, b = _positive(a, "a"), _positive(b, "b")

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
    _positive(radius, "radius")
    _positive(k, "k")
    return np.array([_point(center, "center")])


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

    x0, x1, y0, y1 = _extent(extent)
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


# -- the non-singular field -----------------------------------------------------------------
def min_norm_bound(field: GuidingField, theta: ArrayLike) -> NDArray[np.float64]:
    """The infimum over all positions ``P X`` of ``|chi_P(P X, theta)|`` (all n+1 components).

    math.md section 3: with ``d = f'(theta)`` and ``u = K phi`` (which ranges over all of
    ``R^n`` as ``P X`` does), ``chi_P = s (d, 1) + A u`` with ``A = [[-G_x], [g d^T]]``. The
    vector ``m = (g G_x^-1 d, 1)`` is orthogonal to the range of ``A`` (that is why
    ``chi_x = 0`` forces ``chi_theta = s (1 + g sum d_i^2 / g_xi) != 0``), so the distance
    of ``chi_P`` from zero is at least the component along ``m``::

        inf |chi_P| = (1 + g sum_i d_i^2 / g_xi) / sqrt(1 + g^2 sum_i d_i^2 / g_xi^2)  > 0

    attained where ``chi_P`` is parallel to ``m`` (:func:`min_norm_point`); for
    ``g = g_x = 1`` it is ``sqrt(1 + |f'|^2)``, reached on the path itself. It does not
    depend on ``K``, nor on the travel direction ``s``.

    Parameters
    ----------
    field : GuidingField
        The non-singular field.
    theta : array_like
        Values of ``theta``.

    Returns
    -------
    ndarray, shape ``np.shape(theta)``

    Examples
    --------
    >>> from coopgvf.paths import Ellipse
    >>> fld = GuidingField(Ellipse(2.0, 1.0), k=3.0, g=0.5)
    >>> b = min_norm_bound(fld, np.linspace(0, 2 * np.pi, 5))
    >>> bool(np.all(b > 0)), b.shape
    (True, (5,))
    """
    d = field.path.derivative(np.asarray(theta, dtype=float), 1)
    num = 1.0 + field.g * np.sum(d**2 / field.g_x, axis=-1)
    den = np.sqrt(1.0 + field.g**2 * np.sum(d**2 / field.g_x**2, axis=-1))
    return num / den


def min_norm_point(field: GuidingField, theta: float) -> NDArray[np.float64]:
    """The position ``P X`` where ``|chi_P(., theta)|`` attains :func:`min_norm_bound`.

    There ``chi_P = c m`` with ``m = (g G_x^-1 d, 1)``, ``d = f'(theta)`` and
    ``c = s (1 + g sum d_i^2/g_xi) / (1 + g^2 sum d_i^2/g_xi^2)``; solving
    ``chi_x = s d - G_x K phi = c g G_x^-1 d`` gives
    ``phi = K^-1 G_x^-1 (s - c g G_x^-1) d``.

    Examples
    --------
    >>> fld = GuidingField(Circle(1.0))       # g = g_x = 1: the minimum is on the path
    >>> np.round(min_norm_point(fld, 0.0), 12) + 0.0
    array([1., 0.])
    """
    theta = _finite(theta, "theta")
    f, d = field.path.evaluate_with_derivatives(theta, 1)
    s, g, gx = field.sign, field.g, field.g_x
    c = s * (1.0 + g * np.sum(d**2 / gx)) / (1.0 + g**2 * np.sum(d**2 / gx**2))
    return f + (s - c * g / gx) * d / (gx * field.k)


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


def _slice_points(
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


def _default_extent(points: NDArray[np.float64]) -> tuple[float, float, float, float]:
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    pad = 0.3 * max(float(np.max(hi - lo)), 1.0)
    return (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)


def _check_field(path: AbstractPath, field: GuidingField) -> None:
    if not isinstance(field, GuidingField):
        raise PortraitError(f"field must be a GuidingField, got {type(field).__name__}")
    if not isinstance(path, AbstractPath):
        raise PortraitError(f"path must be an AbstractPath, got {type(path).__name__}")
    if path.dim != field.dim or path.dim not in (2, 3):
        raise PortraitError(
            f"path and field must both be 2-D or both 3-D, got a {path.dim}-D path and a "
            f"{field.dim}-D field"
        )


def plot_field_slice(
    path: AbstractPath,
    field: GuidingField,
    theta: float,
    *,
    extent: Sequence[float] | None = None,
    ax: Axes | None = None,
) -> Axes:
    """The non-singular field at one value of ``theta``, in the plane of the path.

    Streamlines of the in-plane components ``chi_x`` of ``chi_P(P X, theta)`` on a grid, over a
    background shaded by the full norm ``|chi_P|`` (all ``n + 1`` components, colourbar), with
    the path and the point ``f(theta)``. For a 3-D path the plane is the slice
    ``z = f_z(theta)``, its streamlines show ``(chi_x, chi_y)`` and the path is drawn as its
    x-y projection.

    Parameters
    ----------
    path : AbstractPath
        The path (2-D, or 3-D for a slice); usually ``field.path``.
    field : GuidingField
        The non-singular field.
    theta : float
        The value of ``theta`` (rad) at which to cut the extended space.
    extent : (xmin, xmax, ymin, ymax), optional
        The rectangle drawn (m); by default the path's bounding box plus a margin.
    ax : matplotlib.axes.Axes, optional
        2-D axes to draw on; by default new axes on a new figure.

    Returns
    -------
    matplotlib.axes.Axes
        The axes; the path is the line labelled ``"path"`` (its data are
        :func:`path_samples` of the path), the shading a ``QuadMesh`` with a colourbar.

    Examples
    --------
    >>> ax = plot_field_slice(Circle(1.0), GuidingField(Circle(1.0)), 0.5)
    >>> ax.get_title()
    'non-singular field at $\\\\theta$ = 0.5 rad'
    >>> [line.get_label() for line in ax.get_lines()][:2]
    ['path', '$f(\\\\theta)$']
    """
    _check_field(path, field)
    theta = _finite(theta, "theta")
    _, points = path_samples(path, theta)
    x0, x1, y0, y1 = _default_extent(points) if extent is None else _extent(extent)
    if ax is None:
        fig = Figure(figsize=(7.0, 6.0), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
    xs, ys = np.linspace(x0, x1, _SLICE_GRID), np.linspace(y0, y1, _SLICE_GRID)
    chi = field.extended(_slice_points(path, theta, xs, ys), theta)
    norm = np.linalg.norm(chi, axis=-1)
    mesh = ax.pcolormesh(xs, ys, norm, shading="gouraud", cmap=_NORM_CMAP,
                         norm=mcolors.PowerNorm(0.5, vmin=0.0, vmax=float(norm.max())))
    cbar = ax.figure.colorbar(mesh, ax=ax, shrink=0.9)
    cbar.set_label(rf"$|\chi_P|$ (all {path.dim + 1} components)")
    ax.streamplot(xs, ys, chi[..., 0], chi[..., 1], color="white", linewidth=0.7,
                  density=1.3, arrowsize=0.9)
    ax.plot(points[:, 0], points[:, 1], color=PATH_COLOR, lw=2.5, label="path", zorder=4)
    here = np.asarray(path.evaluate(theta), dtype=float)
    ax.plot([here[0]], [here[1]], marker="*", ms=16, color="gold", mec="k", ls="none",
            label=r"$f(\theta)$", zorder=5)
    if path.dim == 2:
        # math.md section 3: where chi_x = 0, chi_theta = s (1 + g sum f_i'^2 / g_xi) != 0
        d = np.asarray(field.path.derivative(theta, 1), dtype=float)
        sink = here + field.sign * d / (field.g_x * field.k)
        chi_theta = abs(1.0 + field.g * float(np.sum(d**2 / field.g_x)))
        ax.plot([sink[0]], [sink[1]], marker="o", ms=8, color="white", mec="k", ls="none",
                label=rf"$\chi_x = 0$ (there $|\chi_\theta|$ = {chi_theta:.3g})", zorder=5)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    where = "" if path.dim == 2 else f", slice z = {here[2]:.3g} m"
    ax.set_title(rf"non-singular field at $\theta$ = {theta:.3g} rad{where}")
    ax.legend(loc="upper right", fontsize="small", framealpha=0.9)
    return ax


def plot_norm_along_theta(
    field: GuidingField,
    theta: float = 0.0,
    *,
    extent: Sequence[float] | None = None,
    ax: Axes | None = None,
) -> Axes:
    """``|chi_P|`` against ``theta``: on the path, its minimum over the slice, and the bound.

    Three curves over one period of a closed path (else ``theta +- 2 pi``): the norm at the
    path point ``f(theta)`` (``sqrt(1 + |f'|^2)``), the minimum over the grid of
    :func:`plot_field_slice` at each ``theta``, and the analytic infimum over every position,
    :func:`min_norm_bound`. The y axis starts at 0: the field never comes near it.

    Parameters
    ----------
    field : GuidingField
        The non-singular field.
    theta : float
        The ``theta`` of the slice drawn next to it (a vertical line marks it).
    extent : (xmin, xmax, ymin, ymax), optional
        The grid over which the minimum is taken (default as in :func:`plot_field_slice`).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default new axes on a new figure.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> ax = plot_norm_along_theta(GuidingField(Circle(1.0)))
    >>> [line.get_label() for line in ax.get_lines()][:3]
    ['on the path', 'minimum over the slice grid', 'infimum over all positions (analytic)']
    """
    path = field.path
    _check_field(path, field)
    theta = _finite(theta, "theta")
    thetas, points = path_samples(path, theta, 241)
    x0, x1, y0, y1 = _default_extent(points) if extent is None else _extent(extent)
    if ax is None:
        fig = Figure(figsize=(7.0, 5.0), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
    xs, ys = np.linspace(x0, x1, _BOUND_GRID), np.linspace(y0, y1, _BOUND_GRID)
    grid_min = np.linalg.norm(
        field.extended(_slice_points(path, thetas, xs, ys), thetas[:, None, None]), axis=-1
    ).min(axis=(1, 2))
    on_path = field.norm(points, thetas)
    bound = min_norm_bound(field, thetas)
    ax.plot(thetas, on_path, color=PATH_COLOR, lw=2, label="on the path")
    ax.plot(thetas, grid_min, color="tab:blue", lw=2, ls="--", label="minimum over the slice grid")
    ax.plot(thetas, bound, color="k", lw=1.2, label="infimum over all positions (analytic)")
    ax.axvline(theta, color="0.5", lw=1, ls=":", label=rf"$\theta$ = {theta:.3g} rad")
    ax.set_ylim(0.0, 1.1 * float(max(on_path.max(), grid_min.max())))
    ax.set_xlim(thetas[0], thetas[-1])
    ax.set_xlabel(r"$\theta$ (rad)")
    ax.set_ylabel(r"$|\chi_P|$")
    ax.set_title(rf"norm of the non-singular field along $\theta$ (min {bound.min():.3g} > 0)")
    ax.grid(True, alpha=0.4)
    ax.legend(loc="lower right", fontsize="small", framealpha=0.9)
    if np.all(field.g_x == field.g):
        ax.text(0.02, 0.03, "g = g_x: the infimum is\nattained on the path itself",
                transform=ax.transAxes, fontsize="small", va="bottom",
                bbox=dict(boxstyle="round", fc="white", ec="0.7"))
    return ax


# -- the paper's Fig. 1 ---------------------------------------------------------------------
def plot_figure1(radius: float = 1.0, k: float = 1.0, *, fig: Figure | None = None) -> Figure:
    """The paper's Fig. 1 for a circle: the ordinary field's singular point, lifted away.

    (a) the circle in the plane; (b) the same path lifted into ``(x, y, theta)`` as the helix
    ``(x, y) = f(theta)``; (c) the ordinary field of the circle (streamlines over its norm),
    with its singular centre marked by a red ``x`` labelled "singular point"; (d) the
    non-singular field ``chi_P`` of :class:`~coopgvf.field.GuidingField` around the helix
    (normalised arrows at a grid of ``(x, y, theta)`` points).

    Parameters
    ----------
    radius : float
        Radius of the circle (m).
    k : float
        Gain of both fields (``g = 1``).
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw on; by default a new 13 x 11 in figure.

    Returns
    -------
    matplotlib.figure.Figure
        Axes (a)-(d) in order; (b) and (d) are 3-D.

    Examples
    --------
    >>> fig = plot_figure1()
    >>> [ax.name for ax in fig.axes[:4]]
    ['rectilinear', '3d', 'rectilinear', '3d']
    """
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)

    radius, k = _positive(radius, "radius"), _positive(k, "k")
    if fig is None:
        fig = Figure(figsize=(13.0, 11.0), dpi=DPI, layout="constrained")
    path = Circle(radius)
    field = GuidingField(path, k=k, g=1.0)
    half = 1.6 * radius
    t_lift = np.linspace(0.0, 4 * np.pi, 400)
    ring = path.evaluate(t_lift)

    # (a) the circle
    ax_a = fig.add_subplot(2, 2, 1)
    ax_a.plot(ring[:, 0], ring[:, 1], color=PATH_COLOR, lw=2.5, label=f"circle, r = {radius:g} m")
    ax_a.plot([0.0], [0.0], "k+", ms=10, label="centre")
    ax_a.set_xlim(-half, half)
    ax_a.set_ylim(-half, half)
    ax_a.set_aspect("equal", adjustable="box")
    ax_a.set_xlabel("x (m)")
    ax_a.set_ylabel("y (m)")
    ax_a.set_title("(a) a closed planar path: homologous to a circle")
    ax_a.grid(True, alpha=0.4)
    ax_a.legend(loc="upper right", fontsize="small")

    # (b) the lifted path
    ax_b = fig.add_subplot(2, 2, 2, projection="3d")
    _draw_helix(ax_b, ring, t_lift, half)
    ax_b.plot(ring[:200, 0], ring[:200, 1], np.zeros(200), color="0.5", ls="--", lw=1,
              label=r"its projection $\Pi$ (the circle)")
    ax_b.set_title(r"(b) lifted into $(x, y, \theta)$: homologous to a line")
    ax_b.legend(loc="upper left", fontsize="small")

    # (c) the ordinary field
    ax_c = fig.add_subplot(2, 2, 3)
    xs = ys = np.linspace(-half, half, 201)
    gx, gy = np.meshgrid(xs, ys)
    chi = ordinary_field_circle(gx, gy, radius, k)
    norm = np.linalg.norm(chi, axis=-1)
    mesh = ax_c.pcolormesh(xs, ys, norm, shading="gouraud", cmap=_NORM_CMAP,
                           norm=mcolors.PowerNorm(0.5, vmin=0.0, vmax=float(norm.max())))
    # the colourbar sits in an inset of (c), so that the figure's axes are the four panels
    cbar = fig.colorbar(mesh, cax=ax_c.inset_axes((1.04, 0.0, 0.045, 1.0)))
    cbar.set_label(r"$|\chi|$ (ordinary field)")
    ax_c.streamplot(xs, ys, chi[..., 0], chi[..., 1], color="white", linewidth=0.7,
                    density=1.2, arrowsize=0.9)
    ax_c.plot(ring[:200, 0], ring[:200, 1], color=PATH_COLOR, lw=2.5, label="path")
    sing = singular_points_circle(radius, k)
    ax_c.plot(sing[:, 0], sing[:, 1], "x", color="red", ms=14, mew=3, ls="none",
              label=r"singular point ($\chi = 0$)", zorder=5)
    ax_c.annotate("singular point", xy=(sing[0, 0], sing[0, 1]),
                  xytext=(sing[0, 0] + 0.25 * radius, sing[0, 1] + 0.3 * radius),
                  color="red", fontsize="medium", fontweight="bold",
                  bbox=dict(boxstyle="round", fc="white", ec="red", alpha=0.85))
    ax_c.set_xlim(-half, half)
    ax_c.set_ylim(-half, half)
    ax_c.set_aspect("equal", adjustable="box")
    ax_c.set_xlabel("x (m)")
    ax_c.set_ylabel("y (m)")
    ax_c.set_title(
        rf"(c) ordinary field $E\nabla\phi - k\phi\nabla\phi$ (k = {k:g}): zero at the centre"
    )
    ax_c.legend(loc="upper right", fontsize="small", framealpha=0.9)

    # (d) the non-singular field around the helix
    ax_d = fig.add_subplot(2, 2, 4, projection="3d")
    _draw_helix(ax_d, ring, t_lift, half)
    q = np.linspace(-1.3 * radius, 1.3 * radius, 5)
    qt = np.linspace(0.5, 4 * np.pi - 0.5, 5)
    px, py, pt = np.meshgrid(q, q, qt, indexing="ij")
    vec = field.extended(np.stack([px, py], axis=-1), pt)
    unit = vec / np.linalg.norm(vec, axis=-1, keepdims=True)
    length = 0.35 * radius
    ax_d.quiver(px.ravel(), py.ravel(), pt.ravel(), *(unit[..., j].ravel() for j in range(3)),
                length=length, color="tab:blue", lw=0.9, arrow_length_ratio=0.35,
                label=r"$\chi_P / |\chi_P|$")
    for start, style in zip(_FIGURE1_STARTS, ("-", "--", "-."), strict=True):
        xi = _flow(field, np.array(start) * [radius, radius, 1.0], t_end=float(t_lift[-1]) - 1.5)
        ax_d.plot(xi[:, 0], xi[:, 1], xi[:, 2], color="k", lw=1.4, ls=style)
        ax_d.scatter([xi[0, 0]], [xi[0, 1]], [xi[0, 2]], color="k", s=18, depthshade=False)
    ax_d.plot([], [], color="k", lw=1.4, label="flow lines (one starts at the centre)")
    b = min_norm_bound(field, 0.0)
    ax_d.set_title(rf"(d) non-singular field $\chi_P$: $|\chi_P| \geq$ {float(b):.3g} everywhere")
    ax_d.legend(loc="upper left", fontsize="small")
    fig.suptitle(
        "Fig. 1: the ordinary guiding vector field of a circle has a singular point; "
        "lifted into one more dimension it has none",
        fontsize="large",
    )
    return fig


#: Starting points ``(x / r, y / r, theta)`` of the flow lines drawn in Fig. 1 (d): the
#: first is the centre, the ordinary field's singular point.
_FIGURE1_STARTS = ((0.0, 0.0, 0.3), (1.5, -1.4, 0.2), (-1.45, 1.3, 1.5))


def _flow(field: GuidingField, start: NDArray[np.float64], t_end: float) -> NDArray[np.float64]:
    """A trajectory of ``d(P X, theta)/dt = chi_P`` from ``start``, shape ``(m, n + 1)``."""
    from scipy.integrate import solve_ivp

    n = field.dim
    sol = solve_ivp(lambda t, xi: field.extended(xi[:n], xi[n]), (0.0, t_end), start,
                    rtol=1e-8, atol=1e-10, t_eval=np.linspace(0.0, t_end, 400))
    return sol.y.T


def _draw_helix(ax, ring: NDArray[np.float64], t_lift: NDArray[np.float64], half: float) -> None:
    ax.plot(ring[:, 0], ring[:, 1], t_lift, color=PATH_COLOR, lw=2.5,
            label=r"lifted path $(f(\theta), \theta)$")
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_zlim(0.0, float(t_lift[-1]))
    ax.set_box_aspect((1.0, 1.0, 1.4))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel(r"$\theta$ (rad)")


# -- the command line -----------------------------------------------------------------------
def _build_kind(kind: str, overrides: Sequence[str]) -> tuple[AbstractPath, GuidingField]:
    from coopgvf.scenario import parse_override

    params = dict(PATH_KINDS[kind])
    gains = dict(_FIELD_KEYS)
    for text in overrides:
        parts, value = parse_override(text)
        key = ".".join(parts)
        target = params if key in params else gains if key in gains else None
        if target is None:
            allowed = ", ".join([*params, *gains])
            raise PortraitError(
                f"bad override {text!r}: a {kind} path takes --set {allowed}"
            )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise PortraitError(f"bad override {text!r}: {key} must be a number")
        target[key] = float(value)
    builders: dict[str, Callable[..., AbstractPath]] = {
        "circle": Circle,
        "ellipse": Ellipse,
        "lemniscate": Lemniscate,
        "trefoil": lambda scale: Trefoil(scale, dim=2),
    }
    path = builders[kind](**params)
    return path, GuidingField(path, k=gains["k"], g=gains["g"])


def _unknown_source(source: str) -> PortraitError:
    from coopgvf.scenario import builtin_names

    return PortraitError(
        f"unknown source {source!r}: give a scenario file, a built-in scenario "
        f"({', '.join(builtin_names())}), a path kind ({', '.join(PATH_KINDS)}) or figure1"
    )


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", name).strip("-.") or "portrait"


def field_portrait(
    source: str, theta: float | None = 0.0, overrides: Sequence[str] = ()
) -> tuple[Figure, str]:
    """The figure ``coopgvf field SOURCE`` writes, and the name of its default file.

    Parameters
    ----------
    source : str
        ``"figure1"`` or ``"circle"`` (the Fig. 1 comparison, :func:`plot_figure1`); a path
        kind among ``ellipse``, ``lemniscate``, ``trefoil`` (2-D); or a scenario file or
        built-in scenario name. For all but Fig. 1 the figure is :func:`plot_field_slice` at
        ``theta`` beside :func:`plot_norm_along_theta`.
    theta : float or None
        The slice's ``theta`` (rad); ``None`` means 0.
    overrides : sequence of str
        ``KEY=VALUE``: for a scenario, as ``coopgvf run --set``; for a path kind, its
        parameters (:data:`PATH_KINDS`) and the gains ``k``, ``g``.

    Returns
    -------
    (matplotlib.figure.Figure, str)
        The figure (at :data:`DPI`) and a file-name-safe name (the kind or scenario name).

    Raises
    ------
    PortraitError
        For an unknown source or a bad override or value.
    coopgvf.errors.ScenarioError
        For an invalid scenario file.

    Examples
    --------
    >>> fig, name = field_portrait("lemniscate", 0.5)
    >>> name, [ax.get_xlabel() for ax in fig.axes if ax.get_label() != "<colorbar>"]
    ('lemniscate', ['x (m)', '$\\\\theta$ (rad)'])
    """
    from coopgvf.scenario import builtin_names, load_scenario

    if not isinstance(source, str | os.PathLike):
        raise PortraitError(f"source must be a file name or a name, got {source!r}")
    source = os.fspath(source)
    theta = 0.0 if theta is None else _finite(theta, "theta")
    overrides = list(overrides or ())
    if source in _FIGURE1_SOURCES:
        path, field = _build_kind("circle", overrides)
        return plot_figure1(path.radius, float(field.k[0])), source
    if source in PATH_KINDS:
        path, field = _build_kind(source, overrides)
        name = source
        title = f"{source} {_describe_params(path)}"
    elif Path(source).is_file() or source in builtin_names():
        scenario = load_scenario(source, overrides)
        field = scenario.build_system().field
        path, name = field.path, scenario.name
        title = f"scenario {scenario.name} ({type(path).__name__} path, {path.dim}-D)"
    else:
        raise _unknown_source(source)
    fig = Figure(figsize=(14.0, 6.0), dpi=DPI, layout="constrained")
    plot_field_slice(path, field, theta, ax=fig.add_subplot(1, 2, 1))
    plot_norm_along_theta(field, theta, ax=fig.add_subplot(1, 2, 2))
    gains = f"k = {_fmt_list(field.k)}, g = {field.g:g}"
    fig.suptitle(f"Non-singular guiding vector field of {title}, {gains}")
    return fig, _safe_name(name)


def _describe_params(path: AbstractPath) -> str:
    names = [n for n in ("radius", "a", "b", "scale") if hasattr(path, n)]
    return "(" + ", ".join(f"{n} = {getattr(path, n):g}" for n in names) + ")"


def _fmt_list(values) -> str:
    values = np.asarray(values, dtype=float)
    if np.all(values == values[0]):
        return f"{values[0]:g}"
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def save_portrait(fig: Figure, target: str | os.PathLike, *, dpi: float = DPI) -> Path:
    """Write ``fig`` atomically to ``target`` (format from its suffix; parents created).

    Raises
    ------
    PortraitError
        If the suffix is not a format matplotlib writes.
    """
    target = Path(target)
    fmt = _output_format(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(target, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def _output_format(target: Path) -> str:
    fmt = target.suffix.lower().lstrip(".")
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise PortraitError(
            f"cannot write {str(target)!r}: the file name must end in one of "
            f"{', '.join('.' + f for f in sorted(supported))} (e.g. .png or .pdf)"
        )
    return fmt


def cli_main(args) -> int:
    """``coopgvf field SOURCE [--out FILE] [--theta THETA] [--set KEY=VALUE ...]``.

    Writes :func:`field_portrait` of ``args.source`` to ``args.out`` (default
    ``out/field-<name>.png``) and returns 0; errors are raised as
    :class:`~coopgvf.errors.CoopGVFError` for the command line to print as one line.
    """
    out = getattr(args, "out", None)
    if out:
        _output_format(Path(out))  # refuse a bad file name before drawing
    fig, name = field_portrait(
        args.source, getattr(args, "theta", None), getattr(args, "overrides", None) or ()
    )
    target = Path(out) if out else Path("out") / f"field-{name}.png"
    written = save_portrait(fig, target)
    print(f"field portrait written to {written}")
    return 0


# -- validation helpers ---------------------------------------------------------------------
def _finite(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PortraitError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise PortraitError(f"{name} must be finite, got {value!r}")
    return v


def _positive(value, name: str) -> float:
    v = _finite(value, name)
    if v <= 0:
        raise PortraitError(f"{name} must be > 0, got {value!r}")
    return v


def _point(value, name: str) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise PortraitError(f"{name} must be two finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1])


def _extent(value) -> tuple[float, float, float, float]:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)) or arr[0] >= arr[1] or arr[2] >= arr[3]:
        raise PortraitError(
            f"extent must be (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, "
            f"got {value!r}"
        )
    return float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3])
