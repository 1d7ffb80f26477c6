"""Drawing the non-singular field: a slice at one ``theta``, and its norm along ``theta``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib import colors as mcolors
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from coopgvf.model.field import GuidingField
from coopgvf.model.paths import AbstractPath, Circle  # noqa: F401  (Circle: the doctests use it)
from coopgvf.studies.portraits.bound import min_norm_bound
from coopgvf.studies.portraits.checks import check_extent, check_field, check_finite
from coopgvf.studies.portraits.slices import default_extent, path_samples, slice_points
from coopgvf.studies.portraits.style import DPI, NORM_CMAP, PATH_COLOR

__all__ = ["plot_field_slice", "plot_norm_along_theta"]

_SLICE_GRID = 121
_BOUND_GRID = 61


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
    check_field(path, field)
    theta = check_finite(theta, "theta")
    _, points = path_samples(path, theta)
    x0, x1, y0, y1 = default_extent(points) if extent is None else check_extent(extent)
    if ax is None:
        fig = Figure(figsize=(7.0, 6.0), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
    xs, ys = np.linspace(x0, x1, _SLICE_GRID), np.linspace(y0, y1, _SLICE_GRID)
    chi = field.extended(slice_points(path, theta, xs, ys), theta)
    norm = np.linalg.norm(chi, axis=-1)
    mesh = ax.pcolormesh(xs, ys, norm, shading="gouraud", cmap=NORM_CMAP,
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
        # docs/theory.md section 3: where chi_x = 0, chi_theta = s (1 + g sum f_i'^2 / g_xi) != 0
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
    check_field(path, field)
    theta = check_finite(theta, "theta")
    thetas, points = path_samples(path, theta, 241)
    x0, x1, y0, y1 = default_extent(points) if extent is None else check_extent(extent)
    if ax is None:
        fig = Figure(figsize=(7.0, 5.0), dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
    xs, ys = np.linspace(x0, x1, _BOUND_GRID), np.linspace(y0, y1, _BOUND_GRID)
    grid_min = np.linalg.norm(
        field.extended(slice_points(path, thetas, xs, ys), thetas[:, None, None]), axis=-1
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
