"""The scene of an animation: the figure, its artists, and what is drawn at each frame.

The left panel shows the run in ``{I}``, the right one the same instant in ``{P}``; each frame
moves the data of a fixed set of artists and draws them over a cached image of everything that
stays still (see :class:`Scene`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from coopgvf.outputs.presentation import agent_colors, heading_vectors, path_inertial, path_points

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["Scene"]

_PATH_SAMPLES = 240
_TRAIL_POINTS = 60
_PATH_COLOR = "0.55"
_FIGSIZE = {2: (10.0, 4.8), 3: (11.0, 5.2)}
_AXIS_LABELS = ("x (m)", "y (m)", "z (m)")


def _bounds(*arrays: NDArray | None, dim: int) -> NDArray[np.float64]:
    """``(2, dim)`` finite min and max over every point of ``arrays``, padded by 6 %."""
    pts = [np.asarray(a, dtype=float).reshape(-1, dim) for a in arrays if a is not None]
    pts = np.concatenate(pts) if pts else np.zeros((0, dim))
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) == 0:
        return np.array([[-1.0] * dim, [1.0] * dim])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = hi - lo
    pad = 0.06 * np.maximum(span, 0.05 * max(float(span.max()), 1e-9)) + 1e-9
    return np.array([lo - pad, hi + pad])


# -- the figure ----------------------------------------------------------------------------------
class _Canvas(FigureCanvasAgg):
    """An Agg canvas that ignores ``draw_idle``: after each frame :class:`FuncAnimation` asks
    for a full redraw, but the frames are rendered by :meth:`Scene.render` instead."""

    def draw_idle(self, *args, **kwargs) -> None:
        pass


def _even_size(figsize: tuple[float, float], dpi: float) -> tuple[float, float]:
    """``figsize`` rounded to an even number of pixels each way at ``dpi`` (for H.264)."""
    return tuple(max(2, 2 * round(v * dpi / 2)) / dpi for v in figsize)


class Scene:
    """The figure and its artists: :meth:`update` moves the moving artists to one frame and
    :meth:`render` draws them over a cached image of everything that stays still."""

    def __init__(
        self, result: SimulationResult, indices: NDArray[np.intp], trail: float, dpi: float
    ):
        self.result = result
        self.indices = indices
        self.trail = trail
        self.dim = dim = result.dim
        self.t = np.asarray(result.t, dtype=float)
        self.x_i = np.asarray(result.position, dtype=float)
        self.x_p = np.asarray(result.position_moving, dtype=float)
        self.target = np.asarray(result.target_position, dtype=float)
        self.heading = heading_vectors(result)
        self.edges = np.asarray(result.edges, dtype=int).reshape(-1, 2) - 1
        self.colors = np.array([to_rgba(c) for c in agent_colors(result.n_agents)])
        pts = path_points(result, _PATH_SAMPLES)
        self.path_i = path_inertial(result, pts, indices)

        dt = float(np.median(np.diff(self.t))) if len(self.t) > 1 else 1.0
        window = max(1, round(trail / dt)) if dt > 0 else 1
        self.trail_step = max(1, window // _TRAIL_POINTS)

        bounds_i = _bounds(self.x_i, self.target, self.path_i, dim=dim)
        bounds_p = _bounds(self.x_p, pts, dim=dim)
        if dim == 2:  # panels as wide as their data (equal axes), on one row of fixed height
            aspect = [float(np.clip((b[1, 0] - b[0, 0]) / (b[1, 1] - b[0, 1]), 0.45, 2.8))
                      for b in (bounds_i, bounds_p)]
            height = _FIGSIZE[2][1]
            widths = [a * (height - 1.3) + 1.0 for a in aspect]
            figsize = (float(np.clip(sum(widths) + 1.6, 7.0, 14.0)), height)
        else:
            widths, figsize = [1.0, 1.0], _FIGSIZE[3]
        fig = Figure(figsize=_even_size(figsize, dpi), dpi=dpi, layout="constrained")
        _Canvas(fig)
        self.fig = fig
        proj = "3d" if dim == 3 else None
        grid = fig.add_gridspec(1, 2, width_ratios=widths)
        ax_i = fig.add_subplot(grid[0, 0], projection=proj)
        ax_p = fig.add_subplot(grid[0, 1], projection=proj)
        ax_i.set_title("in {I} (inertial frame)")
        ax_p.set_title("in {P} (moving frame)")
        for ax, bounds in ((ax_i, bounds_i), (ax_p, bounds_p)):
            self._setup_axes(ax, bounds)
        self.ax_i, self.ax_p = ax_i, ax_p

        lc = self._collection
        empty = np.zeros((0, dim))
        # still: the path in {P} and the target at the origin of {P}
        if pts is not None:
            ax_p.plot(*pts.T, color=_PATH_COLOR, lw=2.0, alpha=0.8, label="path f(theta)")
        ax_p.plot(*np.zeros((1, dim)).T, ls="none", marker="+", color="k", ms=8,
                  label="target (origin)")
        # moving, in the order drawn: {I}: the path carried along, the target's track
        self.path_line_i = ax_i.plot(*empty.T, color=_PATH_COLOR, lw=1.2)[0]
        self.target_track = ax_i.plot(*empty.T, ls="--", color="k", lw=0.9, alpha=0.6)[0]
        # both panels: trails, links, robots
        self.trails = [lc(ax_i, lw=1.6), lc(ax_p, lw=1.6)]
        self.links = [lc(ax_i, lw=1.2, color="k"), lc(ax_p, lw=1.2, color="k")]
        # one scatter per panel for every robot (one artist, however many robots)
        x0 = self.x_i[0]
        kw = dict(s=7.0**2, c=self.colors, edgecolors="k", linewidths=0.6, zorder=3)
        if dim == 3:
            kw["depthshade"] = False  # constant colours (and a small GIF palette)
        self.dots = [ax.scatter(*x0.T, **kw) for ax in (ax_i, ax_p)]
        agents = [Line2D([], [], ls="none", marker="o", ms=7, mfc=c, mec="k", mew=0.6,
                         label=f"agent {i + 1}") for i, c in enumerate(self.colors[:8])]
        # {I}: the target and its heading, on top
        self.target_dot = ax_i.plot(*empty.T, ls="none", marker="s", color="k", ms=6)[0]
        self.heading_line = ax_i.plot(*empty.T, color="k", lw=2.0)[0]
        self.heading_length = 0.08 * float(np.max(bounds_i[1] - bounds_i[0]))
        handles = ax_p.get_legend_handles_labels()[0] + agents
        if dim == 3:  # the top corners of a 3-D box are empty
            ax_p.legend(handles=handles, fontsize="x-small", loc="upper right",
                        ncols=2 if len(handles) > 4 else 1)
        else:  # agents go anywhere in 2-D axes: keep the legend out of them
            ax_p.legend(handles=handles, fontsize="x-small", loc="upper left",
                        bbox_to_anchor=(1.02, 1.0))
        self.clock = fig.suptitle("")
        self._title = f"{result.name}: " if result.name else ""
        self.moving = [
            self.path_line_i, self.target_track, *self.trails, *self.links,
            *self.dots, self.target_dot, self.heading_line, self.clock,
        ]
        self._background = None
        self._background_size: tuple[float, float] | None = None
        self.update(0)
        # lay out once, then keep the layout fixed: no layout pass per frame, no jitter
        fig.canvas.draw()
        fig.set_layout_engine("none")
        self._cache_background()

    def _setup_axes(self, ax, bounds: NDArray[np.float64]) -> None:
        ax.set_xlabel(_AXIS_LABELS[0])
        ax.set_ylabel(_AXIS_LABELS[1])
        ax.set_xlim(bounds[0, 0], bounds[1, 0])
        ax.set_ylim(bounds[0, 1], bounds[1, 1])
        if self.dim == 3:
            ax.set_zlabel(_AXIS_LABELS[2])
            ax.set_zlim(bounds[0, 2], bounds[1, 2])
            span = bounds[1] - bounds[0]
            ax.set_box_aspect(np.maximum(span, 0.35 * span.max()), zoom=0.88)
        else:
            ax.set_aspect("equal", adjustable="box")
        ax.grid(True)

    def _collection(self, ax, **kwargs):
        if self.dim == 3:
            from mpl_toolkits.mplot3d.art3d import Line3DCollection

            coll = Line3DCollection([], **kwargs)
            ax.add_collection3d(coll, autolim=False)
        else:
            coll = LineCollection([], **kwargs)
            ax.add_collection(coll, autolim=False)
        return coll

    # -- drawing ------------------------------------------------------------------------------
    def _cache_background(self) -> None:
        """Draw everything but the moving artists once and keep the pixels."""
        for artist in self.moving:
            artist.set_visible(False)
        try:
            self.fig.canvas.draw()
        finally:
            for artist in self.moving:
                artist.set_visible(True)
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        self._background_size = tuple(self.fig.bbox.size)

    @property
    def pixel_size(self) -> tuple[int, int]:
        """``(width, height)`` of a rendered frame in pixels."""
        return self.fig.canvas.get_width_height()

    def render(self) -> memoryview:
        """The current frame as RGBA bytes (``height x width x 4``)."""
        if self._background is None or tuple(self.fig.bbox.size) != self._background_size:
            self._cache_background()  # the figure was resized (e.g. to even pixels)
        canvas = self.fig.canvas
        canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for artist in self.moving:
            if hasattr(artist, "do_3d_projection"):  # 3-D collections project on request
                artist.do_3d_projection()
            artist.draw(renderer)
        return renderer.buffer_rgba()

    # -- frames ---------------------------------------------------------------------------
    def _trail(self, x: NDArray, k: int) -> tuple[NDArray, NDArray]:
        """Segments ``(N * (m - 1), 2, n)`` of every agent's trail up to sample ``k`` and
        their colours, fading with age."""
        t_k = self.t[k]
        lo = int(np.searchsorted(self.t, t_k - self.trail))
        idx = np.arange(k, lo - 1, -self.trail_step)[::-1]
        if len(idx) < 2:
            return np.zeros((0, 2, self.dim)), np.zeros((0, 4))
        pts = x[idx]  # (m, N, n)
        segs = np.stack([pts[:-1], pts[1:]], axis=2)  # (m-1, N, 2, n)
        segs = segs.transpose(1, 0, 2, 3).reshape(-1, 2, self.dim)
        age = t_k - 0.5 * (self.t[idx[:-1]] + self.t[idx[1:]])
        alpha = np.clip(1.0 - age / self.trail, 0.0, 1.0) ** 1.5 * 0.95
        colors = np.repeat(self.colors[:, None, :], len(idx) - 1, axis=1)
        colors[..., 3] = alpha[None, :]
        return segs, colors.reshape(-1, 4)

    def _links(self, x: NDArray) -> NDArray:
        if len(self.edges) == 0:
            return np.zeros((0, 2, self.dim))
        return np.stack([x[self.edges[:, 0]], x[self.edges[:, 1]]], axis=1)

    @staticmethod
    def _set(line: Line2D, pts: NDArray) -> None:
        pts = np.asarray(pts, dtype=float)
        pts = pts.reshape(-1, pts.shape[-1])
        if pts.shape[-1] == 3:
            line.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        else:
            line.set_data(pts[:, 0], pts[:, 1])

    def update(self, frame: int) -> list:
        """Move every moving artist to frame number ``frame`` (FuncAnimation's callback)."""
        k = int(self.indices[frame])
        if self.path_i is not None:
            self._set(self.path_line_i, self.path_i[frame])
        self._set(self.target_track, self.target[: k + 1])
        self._set(self.target_dot, self.target[k : k + 1])
        tip = self.target[k] + self.heading_length * self.heading[k]
        self._set(self.heading_line, np.stack([self.target[k], tip]))
        for panel, x in enumerate((self.x_i, self.x_p)):
            segs, colors = self._trail(x, k)
            self.trails[panel].set_segments(segs)
            self.trails[panel].set_color(colors)
            self.links[panel].set_segments(self._links(x[k]))
            self.dots[panel].set_offsets(x[k, :, :2])
            if self.dim == 3:
                self.dots[panel].set_3d_properties(x[k, :, 2], "z")
        self.clock.set_text(f"{self._title}t = {self.t[k]:6.2f} s")
        return []
