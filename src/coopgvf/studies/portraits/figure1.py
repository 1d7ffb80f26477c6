"""The paper's Fig. 1: a circle's ordinary field has a singular point; lifted, it has none."""

from __future__ import annotations

import numpy as np
from matplotlib import colors as mcolors
from matplotlib.figure import Figure
from numpy.typing import NDArray

from coopgvf.model.field import GuidingField
from coopgvf.model.paths import Circle
from coopgvf.studies.portraits.bound import min_norm_bound
from coopgvf.studies.portraits.checks import check_positive
from coopgvf.studies.portraits.ordinary import ordinary_field_circle, singular_points_circle
from coopgvf.studies.portraits.style import DPI, NORM_CMAP, PATH_COLOR

__all__ = ["plot_figure1"]


def plot_figure1(radius: float = 1.0, k: float = 1.0, *, fig: Figure | None = None) -> Figure:
    """The paper's Fig. 1 for a circle: the ordinary field's singular point, lifted away.

    (a) the circle in the plane; (b) the same path lifted into ``(x, y, theta)`` as the helix
    ``(x, y) = f(theta)``; (c) the ordinary field of the circle (streamlines over its norm),
    with its singular centre marked by a red ``x`` labelled "singular point"; (d) the
    non-singular field ``chi_P`` of :class:`~coopgvf.model.field.GuidingField` around the helix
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

    radius, k = check_positive(radius, "radius"), check_positive(k, "k")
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
    mesh = ax_c.pcolormesh(xs, ys, norm, shading="gouraud", cmap=NORM_CMAP,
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
