"""The plotly figure of the view: the scene in ``{I}`` and ``{P}``, the errors, the frames.

:func:`view_figure` builds the figure as plain JSON-ready dicts (``data``, ``layout``,
``frames``, ``config``) for plotly.js: the scene in ``{I}`` (the agents drawn as wings oriented
by their attitude, :mod:`coopgvf.outputs.view_glyphs`, their trails, the target and the path
carried by it) and in ``{P}`` (the path, the agents, the formation's links), 2-D axes with equal
scales or 3-D scenes, and below them the path errors, the coordination errors and theta over
time with a cursor at the current time (and, for a run with ``[avoidance]``, the least
distance between agents against the separation, with the obstacles drawn in the scenes:
:mod:`coopgvf.outputs.view_avoidance`). One plotly frame per shown sample moves the agents,
the target, the path in ``{I}`` and the cursors; a slider and play / pause buttons drive them.

For swarms the figure is bounded: at most :data:`MAX_DRAWN` agents are drawn and listed
(evenly chosen), up to :data:`MAX_CLOUD` more as plain dots, at most :data:`MAX_EDGES` edges
named (the worst), each with an envelope of all of them, at most :data:`MAX_FRAMES` frames and
:data:`MAX_SERIES` samples in the plots over time. :func:`choose` makes these choices and the
page says what was left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import to_hex
from numpy.typing import NDArray

from coopgvf.outputs.presentation import agent_colors, path_inertial, path_points
from coopgvf.outputs.view_avoidance import has_avoidance, obstacle_loops
from coopgvf.outputs.view_glyphs import agent_attitude, wing_outline

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["MAX_CLOUD", "MAX_DRAWN", "MAX_EDGES", "MAX_FRAMES", "MAX_SERIES", "PATH_SAMPLES",
           "Choice", "choose", "sample_indices", "view_figure"]

MAX_DRAWN = 24  #: agents drawn as wings, each with its legend entry and lines over time
MAX_CLOUD = 400  #: further agents drawn as dots
MAX_EDGES = 12  #: edges whose coordination error is drawn and named
MAX_FRAMES = 150  #: frames of the animation
MAX_SERIES = 600  #: samples of the plots over time and of the trails
PATH_SAMPLES = 160  #: points along the path

_GREY = "#7f7f7f"


def sample_indices(n_t: int, max_samples: int) -> NDArray[np.intp]:
    """At most ``max_samples`` indices spread evenly over ``range(n_t)``, first and last
    included.

    >>> sample_indices(5, 3).tolist()
    [0, 2, 4]
    """
    if n_t <= 0:
        return np.zeros(0, dtype=np.intp)
    count = max(1, min(int(n_t), int(max_samples)))
    return np.unique(np.round(np.linspace(0, n_t - 1, count)).astype(np.intp))


@dataclass(frozen=True)
class Choice:
    """What the figure shows of a run: 0-based agent and edge indices, sample indices."""

    drawn: NDArray[np.intp]
    cloud: NDArray[np.intp]
    edges: NDArray[np.intp]
    frames: NDArray[np.intp]
    series: NDArray[np.intp]

    def note(self, result: SimulationResult) -> str:
        """One sentence on what is left out ('' when everything is shown)."""
        n, n_t, n_e = result.n_agents, len(result.t), len(result.edges)
        parts = []
        if len(self.drawn) < n:
            dots = f", {len(self.cloud)} more as dots" if len(self.cloud) else ""
            parts.append(f"{len(self.drawn)} of {n} agents drawn (evenly chosen){dots}; the "
                         "plots over time add the largest error of all agents")
        if len(self.edges) < n_e:
            parts.append(f"{len(self.edges)} of {n_e} edges named (the worst) and the "
                         "largest error of all")
        if len(self.frames) < n_t:
            parts.append(f"{len(self.frames)} of {n_t} samples as frames, {len(self.series)} "
                         "in the plots over time")
        return ("Decimated: " + "; ".join(parts) + ".") if parts else ""


def choose(result: SimulationResult) -> Choice:
    """The agents, edges and samples that :func:`view_figure` shows."""
    n = result.n_agents
    drawn = sample_indices(n, MAX_DRAWN)
    rest = np.setdiff1d(np.arange(n), drawn)
    cloud = rest[sample_indices(len(rest), MAX_CLOUD)]
    errors = np.abs(np.asarray(result.coordination_error, dtype=float))
    worst = np.nan_to_num(errors, nan=np.inf).max(axis=0) if errors.size else np.zeros(0)
    edges = np.sort(np.argsort(-worst, kind="stable")[:MAX_EDGES]).astype(np.intp)
    n_t = len(result.t)
    return Choice(drawn, cloud, edges, sample_indices(n_t, MAX_FRAMES),
                  sample_indices(n_t, MAX_SERIES))


class _Rounder:
    """Arrays as flat JSON lists rounded to a number of decimals fit for the scene's size."""

    def __init__(self, extent: float) -> None:
        self.decimals = int(np.clip(4 - math.floor(math.log10(max(extent, 1e-12))), 3, 9))

    def __call__(self, a: Any, decimals: int | None = None) -> list:
        a = np.round(np.asarray(a, dtype=float).ravel(), self.decimals if decimals is None
                     else decimals)
        values = a.tolist()
        if not np.all(np.isfinite(a)):
            values = [v if math.isfinite(v) else None for v in values]
        return values


def _pad3(a: NDArray) -> NDArray[np.float64]:
    a = np.asarray(a, dtype=float)
    if a.shape[-1] == 3:
        return a
    return np.concatenate([a, np.zeros((*a.shape[:-1], 3 - a.shape[-1]))], axis=-1)


def _points(dim: int, pts: NDArray, r: _Rounder, scene: str) -> dict[str, Any]:
    """``x``, ``y`` (and ``z``) of a trace from points ``(k, 3)``, with its axes."""
    out = {"x": r(pts[:, 0]), "y": r(pts[:, 1])}
    if dim == 3:
        out["z"] = r(pts[:, 2])
        out["scene"] = scene
    else:
        out["xaxis"], out["yaxis"] = {"scene": ("x", "y"), "scene2": ("x2", "y2")}[scene]
    return out


def _kind(dim: int) -> str:
    return "scatter3d" if dim == 3 else "scatter"


def _layout(result: SimulationResult, title: str) -> dict[str, Any]:
    unit = result.theta_unit
    axis = {"zeroline": False, "showgrid": True}
    names = ("x (m)", "y (m)", "z (m)")
    layout: dict[str, Any] = {
        "title": {"text": title, "x": 0.01},
        "height": 920, "margin": {"l": 60, "r": 20, "t": 60, "b": 150},
        "legend": {"groupclick": "togglegroup", "itemsizing": "constant"},
        "hovermode": "closest", "template": None, "paper_bgcolor": "white",
        "annotations": [
            {"text": "inertial frame {I}", "xref": "paper", "yref": "paper", "x": 0.0,
             "y": 1.02, "showarrow": False, "xanchor": "left"},
            {"text": "moving frame {P} of the target", "xref": "paper", "yref": "paper",
             "x": 0.53, "y": 1.02, "showarrow": False, "xanchor": "left"},
        ],
    }
    domains = {"scene": [0.0, 0.47], "scene2": [0.53, 1.0]}
    if result.dim == 3:
        for name, dom in domains.items():
            layout[name] = {"domain": {"x": dom, "y": [0.42, 1.0]}, "aspectmode": "data",
                            **{f"{c}axis": {"title": {"text": t}} for c, t in zip(
                                "xyz", names, strict=True)}}
    else:
        for suffix, dom in (("", domains["scene"]), ("2", domains["scene2"])):
            layout[f"xaxis{suffix}"] = {**axis, "domain": dom, "anchor": f"y{suffix}",
                                        "title": {"text": names[0]}}
            layout[f"yaxis{suffix}"] = {**axis, "domain": [0.42, 1.0], "anchor": f"x{suffix}",
                                        "scaleanchor": f"x{suffix}", "title": {"text": names[1]}}
    plots = [("path error (m)", [0.0, 0.3]), (f"coordination error ({unit})", [0.35, 0.65]),
             (f"theta ({unit})", [0.7, 1.0])]
    if has_avoidance(result):  # four plots: the least distance last
        plots = [(label, [0.26 * k, 0.26 * k + 0.22]) for k, (label, _) in enumerate(plots)]
        plots.append(("least distance (m)", [0.78, 1.0]))
    for j, (label, dom) in enumerate(plots, start=3):
        layout[f"xaxis{j}"] = {**axis, "domain": dom, "anchor": f"y{j}",
                               "title": {"text": "time (s)"}}
        layout[f"yaxis{j}"] = {**axis, "domain": [0.0, 0.3], "anchor": f"x{j}",
                               "title": {"text": label}}
    return layout


def _cursors(t: float, plots: int = 3) -> list[dict[str, Any]]:
    return [{"type": "line", "xref": f"x{j}", "yref": f"y{j} domain", "x0": t, "x1": t,
             "y0": 0, "y1": 1, "line": {"color": "black", "width": 1, "dash": "dot"}}
            for j in range(3, 3 + plots)]


def _controls(t: NDArray, frames: NDArray) -> tuple[list, list]:
    span = float(t[frames[-1]] - t[frames[0]]) if len(frames) > 1 else 0.0
    duration = int(np.clip(1000 * span / max(len(frames) - 1, 1), 40, 250))
    step = {"mode": "immediate", "frame": {"duration": 0, "redraw": True},
            "transition": {"duration": 0}}
    slider = {"active": 0, "x": 0.12, "len": 0.88, "y": -0.075, "yanchor": "top",
              "pad": {"t": 0}, "font": {"size": 9},
              "currentvalue": {"prefix": "t = ", "suffix": " s"},
              "steps": [{"method": "animate", "label": f"{t[k]:.4g}",
                         "args": [[str(k)], step]} for k in frames]}
    play = {"frame": {"duration": duration, "redraw": True}, "fromcurrent": True,
            "transition": {"duration": 0}, "mode": "immediate"}
    menu = {"type": "buttons", "direction": "left", "x": 0.0, "y": -0.075, "xanchor": "left",
            "yanchor": "top", "showactive": False,
            "buttons": [{"label": "▶ play", "method": "animate", "args": [None, play]},
                        {"label": "❚❚ pause", "method": "animate", "args": [[None], step]}]}
    return [slider], [menu]


def _agent_hover(result: SimulationResult, i: int) -> str:
    unit = result.theta_unit
    coords = "".join(f"<br>{c} = %{{{c}:.4g}} m" for c in "xyz"[: result.dim])
    return (f"agent {i + 1}<br>t = %{{customdata[0]:.4g}} s{coords}"
            "<br>path error = %{customdata[1]:.3g} m"
            f"<br>coordination error = %{{customdata[2]:.3g}} {unit} (its worst edge)"
            f"<br>theta = %{{customdata[3]:.4g}} {unit}<extra></extra>")


def _agent_coordination(result: SimulationResult, rows: NDArray) -> NDArray[np.float64]:
    """``(len(rows), N)``: the largest ``|coordination error|`` of each agent's edges at the
    samples ``rows`` (NaN for an agent without edges)."""
    out = np.full((len(rows), result.n_agents), np.nan)
    errors = np.abs(np.asarray(result.coordination_error, dtype=float)[rows])
    if len(result.edges):
        ends = np.asarray(result.edges, dtype=np.intp) - 1
        for side in (0, 1):  # np.fmax.at: the largest over the edges at each end
            np.fmax.at(out.T, ends[:, side], errors.T)
    return out


def _significant(a: Any, digits: int = 4) -> list:
    """A flat JSON list of ``a`` to ``digits`` significant digits (errors that decay over
    decades keep their shape); non-finite values become null."""
    return [float(f"{v:.{digits}g}") if math.isfinite(v) else None
            for v in np.asarray(a, dtype=float).ravel().tolist()]


def view_figure(result: SimulationResult, title: str, choice: Choice | None = None
                ) -> dict[str, Any]:
    """The figure of ``result``: ``{"data", "layout", "frames", "config"}`` for plotly.js."""
    choice = choose(result) if choice is None else choice
    dim, kind, unit = result.dim, _kind(result.dim), result.theta_unit
    t = np.asarray(result.t, dtype=float)
    fr, se, drawn = choice.frames, choice.series, choice.drawn
    agents = np.concatenate([drawn, choice.cloud])
    position, moving_p = np.asarray(result.position), np.asarray(result.position_moving)
    x_i, x_p = _pad3(position[fr][:, agents]), _pad3(moving_p[fr][:, agents])  # at the frames
    trail_i, trail_p = _pad3(position[se][:, drawn]), _pad3(moving_p[se][:, drawn])
    target = _pad3(result.target_position)
    finite = np.concatenate([_pad3(position[se][:, agents]).reshape(-1, 3), target[se]])
    finite = finite[np.all(np.isfinite(finite), axis=1)]
    extent = float(np.ptp(finite, axis=0).max()) if len(finite) else 1.0
    r = _Rounder(extent)
    colors = [to_hex(c) for c in agent_colors(result.n_agents)]
    heading, pitch, roll = agent_attitude(result, fr, drawn)
    wings = wing_outline(x_i[:, : len(drawn)], heading, pitch, roll, max(extent, 1e-9) / 30)
    coord_agent = _agent_coordination(result, fr)
    pts = path_points(result, PATH_SAMPLES)
    path_i = path_inertial(result, pts, fr)
    line = "lines"
    data: list[dict[str, Any]] = []

    def add(trace: dict[str, Any]) -> int:
        data.append({"type": kind, **trace})
        return len(data) - 1

    def series(y: NDArray, j: int, sampled: bool = False, **style: Any) -> None:
        """A line over time in the plot ``j``, of ``y`` at every sample (or at ``se``)."""
        add({"type": "scatter", "mode": line, "x": r(t[se], 6),
             "y": _significant(y if sampled else np.asarray(y)[se]), "xaxis": f"x{j}",
             "yaxis": f"y{j}", "hovertemplate":
             f"{style.pop('label')}<br>t = %{{x:.4g}} s<br>%{{y:.4g}}<extra></extra>", **style})

    # -- static traces: the path in {P}, trails, the errors and theta over time ---------------
    if pts is not None:
        add({"mode": line, "name": "path", "legendgroup": "path", "line": {"color": "black"},
             "hoverinfo": "skip", **_points(dim, _pad3(pts), r, "scene2")})
    add({"mode": line, "name": "target", "legendgroup": "target", "hoverinfo": "skip",
         "line": {"color": _GREY, "dash": "dash"}, **_points(dim, target[se], r, "scene")})
    for n, i in enumerate(drawn):
        group, color = f"agent {i + 1}", colors[i]
        style = {"legendgroup": group, "line": {"color": color}, "opacity": 0.45}
        add({"mode": line, "name": group, "hoverinfo": "skip", **style,
             **_points(dim, trail_i[:, n], r, "scene")})
        add({"mode": line, "name": group, "showlegend": False, "hoverinfo": "skip", **style,
             **_points(dim, trail_p[:, n], r, "scene2")})
        series(result.path_error[:, i], 3, name=group, label=f"{group}: path error (m)",
               legendgroup=group, showlegend=False, line={"color": color})
        series(result.theta[:, i], 5, name=group, label=f"{group}: theta ({unit})",
               legendgroup=group, showlegend=False, line={"color": color})
    if len(drawn) < result.n_agents:
        series(np.nanmax(np.asarray(result.path_error)[se], axis=1), 3, True,
               name=f"max of all {result.n_agents}", legendgroup="all agents",
               label="largest path error of all agents (m)", line={"color": "black",
                                                                    "dash": "dot"})
    for k in choice.edges:
        a, b = result.edges[k]
        series(result.coordination_error[:, k], 4, name=f"edge {a}-{b}",
               label=f"edge {a}-{b}: coordination error ({unit})", legendgroup=f"edge {a}-{b}",
               line={"width": 1.5})
    if len(choice.edges) < len(result.edges):
        series(np.nanmax(np.abs(np.asarray(result.coordination_error)[se]), axis=1), 4, True,
               name=f"max |.| of all {len(result.edges)} edges", legendgroup="all edges",
               label=f"largest |coordination error| of all edges ({unit})",
               line={"color": "black", "dash": "dot"})

    # -- a run with [avoidance]: the least distance, the obstacles ----------------------------
    avoid = has_avoidance(result)
    obstacles = obstacle_loops(result)
    carried = []  # the moving obstacles' outlines in {P} (to map into {I} at each frame)
    if avoid:
        sep = float(result.attrs["separation"])
        ends = r(t[[se[0], se[-1]]], 6)
        for key, name, level, color in (
                ("min_distance", "least distance between agents", sep, "#1f77b4"),
                ("min_clearance", "least clearance from an obstacle", 0.5 * sep, "#d62728")):
            if key not in result.extra:
                continue
            series(np.asarray(result.extra[key][1], dtype=float), 6, name=name,
                   label=f"{name} (m)", legendgroup=key, line={"color": color})
            what = "separation" if key == "min_distance" else "separation / 2"
            add({"type": "scatter", "mode": line, "x": ends, "y": [level, level],
                 "xaxis": "x6", "yaxis": "y6", "name": f"{what} ({level:g} m)",
                 "legendgroup": key, "line": {"color": color, "dash": "dash", "width": 1},
                 "hovertemplate": f"{what}: {level:g} m<extra></extra>"})
    for ob in obstacles:
        outline = np.concatenate([np.vstack([loop, np.full((1, dim), np.nan)])
                                  for loop in ob.loops])
        name = f"obstacle {ob.number} ({'fixed in {P}' if ob.moving else 'in {I}'})"
        style = {"mode": line, "name": name, "legendgroup": f"obstacle {ob.number}",
                 "line": {"color": "#8c564b", "width": 1.5},
                 "hovertemplate": f"{name}, radius {ob.radius:g} m<extra></extra>"}
        if dim == 2:
            style.update(fill="toself", fillcolor="rgba(140, 86, 75, 0.25)")
        add({**style, **_points(dim, _pad3(outline), r, "scene2" if ob.moving else "scene")})
        if ob.moving:
            mapped = [path_inertial(result, loop, fr) for loop in ob.loops]
            if mapped[0] is not None:
                carried.append((style, np.concatenate(
                    [np.concatenate([m, np.full((len(fr), 1, dim), np.nan)], axis=1)
                     for m in mapped], axis=1)))

    # -- animated traces: one value per frame -------------------------------------------------
    where = {int(i): n for n, i in enumerate(agents)}
    links = [(where[a - 1], where[b - 1]) for a, b in result.edges
             if a - 1 in where and b - 1 in where and where[a - 1] < len(drawn)
             and where[b - 1] < len(drawn)]

    def moving(j: int) -> list[dict[str, Any]]:
        k = fr[j]
        out = []
        if path_i is not None:
            out.append({"mode": line, "name": "path", "legendgroup": "path", "showlegend": False,
                        "line": {"color": "black"}, "hoverinfo": "skip",
                        **_points(dim, _pad3(path_i[j]), r, "scene")})
        out.append({"mode": "markers", "name": "target", "legendgroup": "target",
                    "showlegend": False, "marker": {"color": _GREY, "size": 9,
                                                    "symbol": "diamond"},
                    "customdata": [[round(float(t[k]), 6)]],
                    "hovertemplate": "target<br>t = %{customdata[0]:.4g} s<extra></extra>",
                    **_points(dim, target[k : k + 1], r, "scene")})
        for style, pts_i in carried:  # the moving obstacles, carried into {I}
            out.append({**style, "showlegend": False, **_points(dim, _pad3(pts_i[j]), r,
                                                                 "scene")})
        for n, i in enumerate(drawn):
            group, color = f"agent {i + 1}", colors[i]
            custom = [r([t[k], result.path_error[k, i], coord_agent[j, i], result.theta[k, i]],
                        6)]
            hover = {"legendgroup": group, "showlegend": False, "name": group,
                     "customdata": custom, "hovertemplate": _agent_hover(result, i)}
            wing = {"mode": line, "line": {"color": color, "width": 3 if dim == 3 else 1.5},
                    "legendgroup": group, "showlegend": False, "name": group,
                    "hoverinfo": "skip", **_points(dim, wings[j, n], r, "scene")}
            if dim == 2:
                wing.update(fill="toself", fillcolor=color)
            out.append(wing)
            out.append({"mode": "markers", "marker": {"color": color, "size": 4}, **hover,
                        **_points(dim, x_i[j, n : n + 1], r, "scene")})
            out.append({"mode": "markers", "marker": {"color": color, "size": 8}, **hover,
                        **_points(dim, x_p[j, n : n + 1], r, "scene2")})
        if links:
            seg = np.full((3 * len(links), 3), np.nan)
            for m, (a, b) in enumerate(links):
                seg[3 * m], seg[3 * m + 1] = x_p[j, a], x_p[j, b]
            out.append({"mode": line, "name": "links", "legendgroup": "links",
                        "line": {"color": _GREY, "width": 1}, "hoverinfo": "skip",
                        **_points(dim, seg, r, "scene2")})
        if len(choice.cloud):
            for frame_points, scene in ((x_i, "scene"), (x_p, "scene2")):
                out.append({"mode": "markers", "name": f"{len(choice.cloud)} other agents",
                            "legendgroup": "other agents", "showlegend": scene == "scene",
                            "marker": {"color": _GREY, "size": 3}, "hoverinfo": "skip",
                            **_points(dim, frame_points[j, len(drawn) :], r, scene)})
        return out

    plots = 4 if avoid else 3
    first = moving(0)
    indices = [add(trace) for trace in first]
    frames = []
    for j, k in enumerate(fr):
        traces = first if j == 0 else moving(j)
        frames.append({"name": str(int(k)), "traces": indices, "layout": {
            "shapes": _cursors(float(t[k]), plots)},
            "data": [{key: v for key, v in tr.items() if key in ("x", "y", "z", "customdata")}
                     for tr in traces]})
    layout = _layout(result, title)
    layout["shapes"] = _cursors(float(t[fr[0]]), plots)
    layout["sliders"], layout["updatemenus"] = _controls(t, fr)
    filename = "".join(c if c.isalnum() or c in "-_" else "_" for c in result.name or "view")
    config = {"displaylogo": False, "showLink": False, "responsive": True,
              "toImageButtonOptions": {"format": "png", "filename": filename, "scale": 2}}
    return {"data": data, "layout": layout, "frames": frames, "config": config}
