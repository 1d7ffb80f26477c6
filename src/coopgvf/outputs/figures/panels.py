"""The paper's four panels of a simulation (Figs. 3 and 5), drawn with matplotlib.

(a) the target and the robots in ``{I}``, (b) the robots and the path in ``{P}`` with the
formation at one instant, (c) the path errors (log scale) and (d) the coordination errors
against time. 3-D results get 3-D axes for (a) and (b).

The module uses matplotlib's object API only: it never imports :mod:`matplotlib.pyplot`,
selects no backend and never calls ``show``. Figures it creates itself are plain
:class:`matplotlib.figure.Figure` objects, not registered with pyplot, so they work headless
and never leak into ``plt.get_fignums()``; save them with ``fig.savefig``. To draw into a
window or a notebook, pass axes of your own (``fig, ax = plt.subplots()``) as ``ax``.

Examples
--------
>>> import numpy as np
>>> from coopgvf import (
...     CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle, simulate)
>>> system = CooperativeSystem(
...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
...     positions=[[2, 1], [1, -2]], thetas=[0, 0],
...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
>>> result = simulate(system, 1.0, output_interval=0.05)
>>> fig = plot_summary(result)
>>> [ax.get_title() for ax in fig.axes]  # doctest: +NORMALIZE_WHITESPACE
['(a) trajectories in {I}', '(b) robots in {P} (formation at t = 0.75 s)',
 '(c) path errors', '(d) coordination errors']
>>> len(plot_path_errors(result).get_lines()) == result.n_agents
True
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D
from numpy.typing import NDArray

from coopgvf.base.atomic import atomic_write
from coopgvf.outputs.figures.crowd import (
    SWARM_THRESHOLD,
    draw_series,
    draw_trajectories,
)
from coopgvf.outputs.figures.separation import has_separation, plot_separation
from coopgvf.outputs.presentation import agent_colors, path_points

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "DEFAULT_FORMATS",
    "FIGURE_FILES",
    "PANEL_NAMES",
    "PATH_ERROR_FLOOR",
    "check_formats",
    "figure_files",
    "plot_coordination_errors",
    "plot_flight",
    "plot_inertial",
    "plot_moving",
    "plot_path_errors",
    "plot_summary",
    "save_figures",
]

#: Path errors below this value (including exact zeros) are drawn at it on the log axis.
PATH_ERROR_FLOOR = 1e-16

#: File stems :func:`save_figures` writes besides ``summary``, in panel order (a)-(d).
PANEL_NAMES = (
    "trajectories_inertial",
    "trajectories_moving",
    "path_errors",
    "coordination_errors",
)

#: The formats :func:`save_figures` writes unless told otherwise.
DEFAULT_FORMATS = ("png",)

_PATH_SAMPLES = 600
_PATH_COLOR = "0.55"
_SUMMARY_FIGSIZE = {2: (12.0, 9.0), 3: (13.0, 10.5)}
_PANEL_FIGSIZE = {2: (6.4, 4.8), 3: (7.0, 6.0)}
_AXIS_LABELS = ("x (m)", "y (m)", "z (m)")


# -- helpers --------------------------------------------------------------------------------
def _new_axes(result: SimulationResult, ax: Axes | None, *, spatial: bool) -> Axes:
    """``ax``, checked against the result's dimension, or new axes on a new figure."""
    want_3d = spatial and result.dim == 3
    if ax is None:
        fig = Figure(figsize=_PANEL_FIGSIZE[3 if want_3d else 2], layout="constrained")
        return fig.add_subplot(projection="3d" if want_3d else None)
    if spatial and _is_3d(ax) != want_3d:
        need = "3-D axes (projection='3d')" if want_3d else "2-D axes"
        raise ValueError(f"a {result.dim}-D result needs {need} for this panel")
    return ax


def _xyz(points: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Coordinates of ``points (..., n)`` as the separate arrays ``ax.plot`` expects."""
    return [points[..., j] for j in range(points.shape[-1])]


def _label_spatial(ax: Axes, dim: int) -> None:
    ax.set_xlabel(_AXIS_LABELS[0])
    ax.set_ylabel(_AXIS_LABELS[1])
    if dim == 3:
        ax.set_zlabel(_AXIS_LABELS[2])
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)


def _legend(ax: Axes, extra: Sequence[Line2D] = ()) -> None:
    """A small legend of the labelled artists plus ``extra`` handles (at most about a dozen:
    :mod:`.crowd` names only the worst agents and edges).

    On 3-D axes it goes in the top-left corner, which the 3-D box leaves empty; a legend of
    more than 8 entries goes beside the axes, outside the data.
    """
    handles, labels = ax.get_legend_handles_labels()
    handles += list(extra)
    labels += [h.get_label() for h in extra]
    if not handles:
        return
    if len(handles) > 8:  # a long legend goes beside the axes (the layout makes room for it)
        ax.legend(handles, labels, fontsize="x-small", loc="upper left",
                  bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    elif _is_3d(ax):
        ax.legend(handles, labels, fontsize="x-small", loc="upper left",
                  ncols=2 if len(handles) > 4 else 1)
    else:
        ax.legend(handles, labels, fontsize="small")


def _is_3d(ax: Axes) -> bool:
    return isinstance(ax, Axes3D)


def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.4")


def _snap(result: SimulationResult, instant: float | None) -> int:
    """Index of the sample nearest ``instant`` (default: 75 % of the run)."""
    t = np.asarray(result.t, dtype=float)
    if instant is None:
        instant = t[0] + 0.75 * (t[-1] - t[0])
    instant = float(instant)
    if not np.isfinite(instant):
        raise ValueError(f"instant must be a finite time in seconds, got {instant!r}")
    return int(np.argmin(np.abs(t - instant)))


def _dot(t: NDArray[np.float64]) -> str:
    """A marker for time series too short to show as a line (one sample)."""
    return "o" if len(t) == 1 else ""


def _fmt_time(value: float) -> str:
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.0f}"


# -- panels ---------------------------------------------------------------------------------
def plot_inertial(
    result: SimulationResult, ax: Axes | None = None, *, path_instants: int = 4
) -> Axes:
    """Panel (a): the trajectories of the target and of the robots in ``{I}``.

    Parameters
    ----------
    result : SimulationResult
        The run to draw (a failed run's partial samples are drawn as they are).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (3-D axes for a 3-D result); by default new axes on a new figure.
    path_instants : int
        The moving path is drawn in ``{I}`` at this many instants spread evenly over the run
        (thin grey lines; 0: none). Skipped when the result carries no path or transform.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on. The target is a dashed black line (start: open square, end: filled
        square); every agent has its own colour (start: open circle, end: filled circle).
    """
    if int(path_instants) != path_instants or path_instants < 0:
        raise ValueError(f"path_instants must be an integer >= 0, got {path_instants!r}")
    ax = _new_axes(result, ax, spatial=True)
    ax.set_title("(a) trajectories in {I}")
    _label_spatial(ax, result.dim)
    n_t = len(result.t)
    if n_t == 0:
        _no_data(ax, "no samples")
        return ax

    # the path in {I} at a few instants, underneath everything else
    points = path_points(result, _PATH_SAMPLES) if result.transform is not None else None
    if points is not None and path_instants > 0:
        ks = np.unique(np.round(np.linspace(0, n_t - 1, int(path_instants))).astype(int))
        times = ", ".join(_fmt_time(float(result.t[k])) for k in ks)
        for j, k in enumerate(ks):
            xi = result.transform.inverse(points, result.target_state[k], float(result.t[k]))
            ax.plot(
                *_xyz(np.asarray(xi)), color=_PATH_COLOR, lw=0.8,
                alpha=0.35 + 0.65 * (j + 1) / len(ks),
                label=f"path at t = {times} s" if j == 0 else "_nolegend_",
            )

    target = result.target_position
    ax.plot(*_xyz(target), ls="--", color="k", lw=1.2, label="target")
    ax.plot(*_xyz(target[:1]), ls="none", marker="s", mfc="none", mec="k", ms=7)
    ax.plot(*_xyz(target[-1:]), ls="none", marker="s", color="k", ms=7)

    colors = agent_colors(result.n_agents)
    x = result.position
    _, extra = draw_trajectories(ax, x, colors, _agent_rank(result))
    if result.n_agents <= SWARM_THRESHOLD:
        for i, color in enumerate(colors):
            ax.plot(*_xyz(x[:1, i]), ls="none", marker="o", mfc="none", mec=color, ms=7)
            ax.plot(*_xyz(x[-1:, i]), ls="none", marker="o", color=color, ms=7)
    else:  # every agent's start and end, one artist each
        ax.scatter(*_xyz(x[0]), s=9, facecolors="none", edgecolors="0.4", lw=0.5)
        ax.scatter(*_xyz(x[-1]), s=9, c=colors, lw=0)

    markers = [
        Line2D([], [], ls="none", marker="o", mfc="none", mec="0.2", label="start"),
        Line2D([], [], ls="none", marker="o", color="0.2", label="end"),
    ]
    _legend(ax, [*extra, *markers])
    return ax


def plot_moving(
    result: SimulationResult, ax: Axes | None = None, *, instant: float | None = None
) -> Axes:
    """Panel (b): the path and the robots in the moving frame ``{P}``, with the formation.

    Parameters
    ----------
    result : SimulationResult
        The run to draw.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on (3-D axes for a 3-D result); by default new axes on a new figure.
    instant : float, optional
        Time (s) at which the formation is marked, snapped to the nearest sample; by default
        about 75 % of the run.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on. The path is one period of ``theta`` for a closed path, else the
        ``theta`` range the agents covered; the formation is one marker per agent, annotated
        with the agent's number, and one black line per communication edge between the
        markers of its two agents (the lines have ``gid="formation-edge"``).
    """
    ax = _new_axes(result, ax, spatial=True)
    _label_spatial(ax, result.dim)
    if len(result.t) == 0:
        ax.set_title("(b) robots in {P}")
        _no_data(ax, "no samples")
        return ax
    k = _snap(result, instant)
    t_k = float(result.t[k])
    ax.set_title(f"(b) robots in {{P}} (formation at t = {t_k:.2f} s)")

    points = path_points(result, _PATH_SAMPLES)
    if points is not None:
        ax.plot(*_xyz(points), color=_PATH_COLOR, lw=2.0, alpha=0.8, label="path f(theta)")

    colors = agent_colors(result.n_agents)
    xp = result.position_moving
    named, extra = draw_trajectories(ax, xp, colors, _agent_rank(result), lw=1.0, alpha=0.9)

    formation = xp[k]
    label = f"formation at t = {t_k:.2f} s"
    if result.n_agents <= SWARM_THRESHOLD:
        for n_edge, (a, b) in enumerate(result.edges):
            ax.plot(*_xyz(formation[[a - 1, b - 1]]), color="k", lw=1.5, gid="formation-edge",
                    label=label if n_edge == 0 else "_nolegend_")
        for i, color in enumerate(colors):
            ax.plot(*_xyz(formation[i : i + 1]), ls="none", marker="o", ms=8, mfc=color,
                    mec="k", gid="formation-agent")
        numbered = range(result.n_agents)
    else:  # a swarm: its edges as one collection, its agents as one scatter
        _swarm_formation(ax, result, formation, colors, label)
        numbered = named
    for i in numbered:
        if result.dim == 3:
            ax.text(*formation[i], f"  {i + 1}", fontsize="small")
        else:
            ax.annotate(str(i + 1), formation[i], xytext=(5, 5), textcoords="offset points",
                        fontsize="small")
    _legend(ax, extra)
    return ax


def _swarm_formation(ax: Axes, result: SimulationResult, formation: NDArray[np.float64],
                     colors: Sequence, label: str) -> None:
    """The formation of a swarm: the edges as one collection, the agents as one scatter."""
    if result.edges:
        ends = np.asarray(result.edges, dtype=np.intp) - 1
        segments = formation[ends]  # (n_edges, 2, dim)
        if result.dim == 3:
            from mpl_toolkits.mplot3d.art3d import Line3DCollection

            edges = Line3DCollection(list(segments), colors="k", lw=0.5, label=label)
            ax.add_collection3d(edges)
        else:
            edges = LineCollection(list(segments), colors="k", lw=0.5, label=label)
            ax.add_collection(edges)
        edges.set_gid("formation-edge")
    dots = ax.scatter(*_xyz(formation), s=12, c=colors, edgecolors="k", lw=0.3)
    dots.set_gid("formation-agent")


def _agent_rank(result: SimulationResult) -> NDArray[np.float64]:
    """What makes an agent one of the worst a legend names: its final path error."""
    if len(result.t) == 0:
        return np.zeros(result.n_agents)
    return np.asarray(result.path_error[-1], dtype=float)


def plot_path_errors(result: SimulationResult, ax: Axes | None = None) -> Axes:
    """Panel (c): every agent's path error ``|P X_i - f(theta_i)|`` against time, log scale.

    Values below :data:`PATH_ERROR_FLOOR` (exact zeros included) are drawn at the floor.

    Parameters
    ----------
    result : SimulationResult
        The run to draw.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default new axes on a new figure.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on, with one line per agent labelled ``"agent i"``.
    """
    ax = _new_axes(result, ax, spatial=False)
    t = np.asarray(result.t, dtype=float)
    errors = np.maximum(np.asarray(result.path_error, dtype=float), PATH_ERROR_FLOOR)
    labels = [f"agent {i + 1}" for i in range(result.n_agents)]
    extra = draw_series(ax, t, errors, labels, agent_colors(result.n_agents),
                        _agent_rank(result), marker=_dot(t))
    if np.any(np.isfinite(errors)):
        ax.set_yscale("log")
    else:  # nothing a log axis could show (no samples, or all non-finite)
        _no_data(ax, "no finite path errors")
    if len(t) > 1 and t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])
    ax.set_title("(c) path errors")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("path error |P X - f(theta)| (m)")
    ax.grid(True, which="major")
    ax.grid(True, which="minor", alpha=0.2)
    _legend(ax, extra)
    return ax


def plot_coordination_errors(result: SimulationResult, ax: Axes | None = None) -> Axes:
    """Panel (d): every edge's coordination error ``theta_i - theta_j - Delta_ij`` vs time.

    Parameters
    ----------
    result : SimulationResult
        The run to draw; with no edges (a single agent) the panel says "no edges".
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; by default new axes on a new figure.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on, with one line per edge labelled ``"edge i-j"`` (linear scale).
    """
    ax = _new_axes(result, ax, spatial=False)
    t = np.asarray(result.t, dtype=float)
    labels = result.edge_labels
    if labels:
        ce = np.asarray(result.coordination_error, dtype=float)
        rank = np.abs(ce[-1]) if len(t) else np.zeros(len(labels))
        extra = draw_series(ax, t, ce, [f"edge {label}" for label in labels],
                            agent_colors(len(labels)), rank, marker=_dot(t))
        _legend(ax, extra)
    else:
        _no_data(ax, "no edges")
    if len(t) > 1 and t[-1] > t[0]:
        ax.set_xlim(t[0], t[-1])
    ax.set_title("(d) coordination errors")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"coordination error ({result.theta_unit})")
    ax.grid(True)
    return ax


# -- figures ----------------------------------------------------------------------------------
def _suptitle(result: SimulationResult) -> str:
    name = result.name or "simulation"
    t = np.asarray(result.t, dtype=float)
    span = ""
    if len(t):
        lo, hi = _fmt_time(float(t[0])), _fmt_time(float(t[-1]))
        span = f", t = {lo} s" if lo == hi else f", t = {lo}-{hi} s"
    agents = f"{result.n_agents} agent{'s' if result.n_agents != 1 else ''}"
    head = f"{name}: {agents} in {result.dim}-D{span}"
    if result.success:
        return f"{head} (success)"
    word = "INTERRUPTED" if result.status == "interrupted" else "FAILED"
    status = f"{word}: {result.message or result.status}"
    return head + "\n" + "\n".join(textwrap.wrap(status, 110))


def plot_summary(
    result: SimulationResult, *, figsize: tuple[float, float] | None = None
) -> Figure:
    """The four panels (a)-(d) of the paper on one 2 x 2 figure.

    Parameters
    ----------
    result : SimulationResult
        The run to draw; a run that did not succeed is drawn as far as it got and its
        title says ``"FAILED: <message>"`` (``"INTERRUPTED: ..."`` for an interrupted run).
    figsize : (float, float), optional
        Figure size in inches (default 12 x 9, or 13 x 10.5 in 3-D).

    Returns
    -------
    matplotlib.figure.Figure
        A new figure (not managed by pyplot; nothing to close) whose axes are (a)-(d) in
        order; (a) and (b) are 3-D axes for a 3-D result.
    """
    three_d = result.dim == 3
    fig = Figure(figsize=figsize or _SUMMARY_FIGSIZE[3 if three_d else 2], layout="constrained")
    spatial = "3d" if three_d else None
    plot_inertial(result, fig.add_subplot(2, 2, 1, projection=spatial))
    plot_moving(result, fig.add_subplot(2, 2, 2, projection=spatial))
    plot_path_errors(result, fig.add_subplot(2, 2, 3))
    plot_coordination_errors(result, fig.add_subplot(2, 2, 4))
    fig.suptitle(_suptitle(result), color="k" if result.success else "tab:red")
    return fig


def plot_flight(result: SimulationResult) -> Figure:
    """Attitude, airspeed and altitude of aircraft flown on JSBSim
    (:mod:`coopgvf.model.flight_dynamics`).

    Four panels against time, one colour per agent: roll (solid) and its command (dotted),
    positive right wing down, and pitch, positive nose up, in degrees (aviation's conventions,
    :mod:`coopgvf.model.aviation`), airspeed and its command, altitude above the WGS84
    ellipsoid; in wind or turbulence, a fifth with the speed of each aircraft's wind estimate.
    """
    from coopgvf.model.aviation import roll_right_wing_down

    ex = {k: v[1] for k, v in result.extra.items()}
    for key in ("roll", "roll_command"):  # aviation's sign, also for runs written before
        if key in result.extra:
            attrs = result.extra[key][2] if len(result.extra[key]) > 2 else {}
            ex[key] = np.degrees(roll_right_wing_down(ex[key], attrs))
    ex["pitch"] = np.degrees(ex["pitch"])
    t = result.t
    windy = "wind_estimate" in ex and (
        any(float(w) != 0.0 for w in result.attrs.get("wind", ()))
        or result.attrs.get("turbulence", "none") != "none")
    rows = 5 if windy else 4
    fig = Figure(figsize=(9.0, 2.0 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True)
    colours = agent_colors(result.n_agents)
    panels = [("roll", "roll_command", "roll (deg, right wing down)"),
              ("pitch", None, "pitch (deg, nose up)"),
              ("airspeed", "airspeed_command", "airspeed (m/s)"),
              ("altitude", None, "altitude (m)")]
    labels = [f"agent {i + 1}" for i in range(result.n_agents)]
    rank = _agent_rank(result)
    handles: list = []
    for ax, (key, cmd, label) in zip(axes, panels, strict=False):
        extra = draw_series(ax, t, ex[key], labels, colours, rank)
        handles = handles or extra
        if cmd is not None and cmd in ex and result.n_agents <= SWARM_THRESHOLD:
            for i in range(result.n_agents):
                ax.plot(t, ex[cmd][:, i], color=colours[i], lw=0.8, ls=":")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("roll and airspeed: measured (solid) and commanded (dotted)")
    shown, names = axes[0].get_legend_handles_labels()
    axes[0].legend([*shown, *handles], [*names, *(h.get_label() for h in handles)],
                   fontsize="small", ncols=min(4, len(shown) + len(handles)))
    if windy:
        w = np.linalg.norm(ex["wind_estimate"], axis=-1)
        draw_series(axes[4], t, w, labels, colours, rank)
        axes[4].set_ylabel("wind estimate (m/s)")
        axes[4].grid(True, alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(_suptitle(result))
    return fig


_PANELS: dict[str, Callable[..., Axes]] = dict(
    zip(PANEL_NAMES, (plot_inertial, plot_moving, plot_path_errors, plot_coordination_errors),
        strict=True)
)


def _save_atomic(fig: Figure, target: Path, fmt: str, dpi: float) -> Path:
    """Save ``fig`` to a temporary file next to ``target``, then move it onto ``target``."""
    return atomic_write(target, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def check_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """The file formats ``formats`` names (a sequence, or one string of comma-separated
    names such as ``"png,pdf"``), lower case and without dots, each once, in order.

    Raises
    ------
    ValueError
        If a name is not a format matplotlib writes, or none is given.

    Examples
    --------
    >>> check_formats("PNG, .pdf,png")
    ('png', 'pdf')
    """
    if isinstance(formats, str):
        formats = formats.split(",")
    fmts = tuple(dict.fromkeys(str(f).strip().lower().lstrip(".") for f in formats))
    supported = FigureCanvasBase.get_supported_filetypes()
    unknown = [f for f in fmts if f not in supported]
    if not fmts or unknown or "" in fmts:
        raise ValueError(f"formats must be comma-separated names of {sorted(supported)}, "
                         f"got {','.join(str(f) for f in formats)!r}")
    return fmts


def figure_files(formats: Sequence[str] = DEFAULT_FORMATS) -> tuple[str, ...]:
    """The files :func:`save_figures` writes in ``formats``, as a run's folder names them
    (under ``figures/``; an aircraft run flown on JSBSim adds ``flight.<format>``, a run with
    ``[avoidance]`` ``separation.<format>``)."""
    return tuple(f"figures/{stem}.{fmt}" for stem in ("summary", *PANEL_NAMES)
                 for fmt in check_formats(formats))


#: The files :func:`save_figures` writes by default (PNG only).
FIGURE_FILES = figure_files()


def _lay_out_once(fig: Figure) -> None:
    """Compute the figure's constrained layout now and keep it for every file saved."""
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)  # measures the texts and places the axes; draws nothing
        fig.set_layout_engine("none")


def save_figures(
    result: SimulationResult,
    directory: str | os.PathLike,
    *,
    formats: str | Sequence[str] = DEFAULT_FORMATS,
    dpi: float = 150,
) -> list[Path]:
    """Write the summary figure and each panel on its own, in every format.

    Files are ``summary``, ``trajectories_inertial``, ``trajectories_moving``,
    ``path_errors`` and ``coordination_errors`` with each extension of ``formats``. Each
    figure is laid out once, then saved in every format; in PNG the summary is drawn once and
    each panel's file is that panel cut out of it (its axes, labels, title and legend), so the
    four panels are not drawn again (in the other formats each panel is a figure of its own).
    Each file is written to a temporary file in ``directory`` and moved onto its name with
    :func:`os.replace`, so an interrupted run never leaves a half-written file under a final
    name. The figures are plain :class:`~matplotlib.figure.Figure` objects, never registered
    with pyplot, so nothing is left open.

    Parameters
    ----------
    result : SimulationResult
        The run to draw.
    directory : str or os.PathLike
        Where to write (created, with its parents, if missing; existing files are replaced).
    formats : str or sequence of str
        File formats matplotlib can write (:func:`check_formats`), e.g. ``("png", "pdf",
        "svg")`` or ``"png,pdf"``; PNG only by default.
    dpi : float
        Resolution of raster formats (a PNG is ``figsize * dpi`` pixels).

    Returns
    -------
    list of pathlib.Path
        The files written: for each figure (summary first, then the panels (a)-(d)), one per
        format in the order given.
    """
    fmts = check_formats(formats)
    dpi = float(dpi)
    if not (np.isfinite(dpi) and dpi > 0):
        raise ValueError(f"dpi must be a positive number, got {dpi!r}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)

    spatial = "3d" if result.dim == 3 else None
    written: list[Path] = []
    summary = plot_summary(result)
    try:
        summary.set_dpi(dpi)
        _lay_out_once(summary)
        crops = _summary_png(summary, out, written) if "png" in fmts else {}
        for fmt in fmts:
            if fmt != "png":
                written.append(_save_atomic(summary, out / f"summary.{fmt}", fmt, dpi))
    finally:
        summary.clear()
    figures: list[tuple[str, Callable[[], Figure]]] = []
    for stem, panel in _PANELS.items():
        is_spatial = panel in (plot_inertial, plot_moving)

        def make(panel=panel, is_spatial=is_spatial) -> Figure:
            size = _PANEL_FIGSIZE[3 if is_spatial and spatial else 2]
            fig = Figure(figsize=size, layout="constrained")
            panel(result, fig.add_subplot(projection=spatial if is_spatial else None))
            return fig

        figures.append((stem, make))
    if "airspeed" in result.extra and "roll" in result.extra:  # aircraft flown on JSBSim
        figures.append(("flight", lambda: plot_flight(result)))
    if has_separation(result):  # a run with [avoidance]
        figures.append(("separation", lambda: plot_separation(result)))
    for stem, make in figures:
        own = [f for f in fmts if not (f == "png" and stem in crops)]
        for image in ([crops[stem]] if "png" in fmts and stem in crops else []):
            written.append(atomic_write(out / f"{stem}.png",
                                        lambda tmp, image=image: _write_png(image, tmp)))
        if not own:
            continue
        fig = make()
        try:
            fig.set_dpi(dpi)  # the layout is computed at the resolution the files are saved at
            _lay_out_once(fig)
            for fmt in own:
                written.append(_save_atomic(fig, out / f"{stem}.{fmt}", fmt, dpi))
        finally:
            fig.clear()  # release the artists now rather than at garbage collection
    order = {name: k for k, name in enumerate(("summary", *_PANELS, "flight", "separation"))}
    written.sort(key=lambda p: (order[p.stem], fmts.index(p.suffix[1:])))
    return written


def _summary_png(summary: Figure, out: Path, written: list[Path]) -> dict[str, NDArray]:
    """Draw ``summary`` once, write it as ``summary.png`` and return each panel's pixels cut
    out of it (its axes with their labels, title and legend), by panel name."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(summary)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba()).copy()
    written.append(atomic_write(out / "summary.png", lambda tmp: _write_png(pixels, tmp)))
    renderer = canvas.get_renderer()
    height, width = pixels.shape[:2]
    pad = 0.08 * summary.dpi  # a little white around each panel
    crops = {}
    for stem, ax in zip(_PANELS, summary.axes[:4], strict=True):
        box = ax.get_tightbbox(renderer)
        x0, x1 = max(int(box.x0 - pad), 0), min(int(np.ceil(box.x1 + pad)), width)
        y0, y1 = max(int(height - box.y1 - pad), 0), min(int(np.ceil(height - box.y0 + pad)),
                                                          height)
        crops[stem] = pixels[y0:y1, x0:x1]
    return crops


def _write_png(pixels: NDArray, target: Path) -> None:
    from PIL import Image

    Image.fromarray(pixels, mode="RGBA").save(target, format="png")
