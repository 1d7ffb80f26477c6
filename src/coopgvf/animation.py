"""Animations of a run: the robots in ``{I}`` and in ``{P}``, side by side, as GIF or MP4.

The left panel shows the run in the inertial frame ``{I}``: the target (a black square with
a line along its heading, and its dashed track so far), the path carried along by the target
(drawn in ``{I}`` at every frame with the transformation's inverse), every robot with a fading
trail, and one black link per communication edge between the robots it joins. The right panel
shows the same instant in the moving frame ``{P}``, where the path stands still. A 3-D run
gets 3-D axes in both panels.

The frames are sampled from the run's output times so that the video plays the run in real
time, capped at 20 s of video: ``n_frames = min(len(t), fps * min(t_end - t_0, 20))`` (or
``fps * duration`` if ``duration`` is given). GIFs are written by Pillow (no ffmpeg needed);
MP4s by the ffmpeg binary that ships with the ``imageio-ffmpeg`` package, never a system one.
Like every output of coopgvf, the file is written to a temporary name in the target
directory and then moved onto its name.

The module uses matplotlib's object API only (no :mod:`matplotlib.pyplot`): each frame
updates the data of a fixed set of artists rather than drawing the figure anew.

Examples
--------
>>> import numpy as np, tempfile
>>> from pathlib import Path
>>> from coopgvf import (
...     CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle, simulate)
>>> system = CooperativeSystem(
...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
...     positions=[[2, 1], [1, -2]], thetas=[0, 0],
...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
>>> result = simulate(system, 1.0, output_interval=0.05)
>>> frame_indices(result, fps=10)  # 1 s of run at 10 frames per second
array([ 0,  2,  4,  7,  9, 11, 13, 16, 18, 20])
>>> with tempfile.TemporaryDirectory() as tmp:
...     out = animate(result, Path(tmp) / "run.gif", fps=10, dpi=30)
...     out.name, out.stat().st_size > 0
('run.gif', True)
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.animation import AbstractMovieWriter, FFMpegWriter, FuncAnimation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.io import atomic_write

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.result import SimulationResult

__all__ = [
    "FORMATS",
    "MAX_VIDEO_SECONDS",
    "AnimationError",
    "animate",
    "cli_main",
    "frame_indices",
    "load_run",
]

#: Formats :func:`animate` writes.
FORMATS = ("gif", "mp4")

#: By default the video plays the run in real time, but never for longer than this (s).
MAX_VIDEO_SECONDS = 20.0

_PATH_SAMPLES = 240
_TRAIL_POINTS = 60
_PATH_COLOR = "0.55"
_FIGSIZE = {2: (10.0, 4.8), 3: (11.0, 5.2)}
_AXIS_LABELS = ("x (m)", "y (m)", "z (m)")


class AnimationError(CoopGVFError):
    """An animation or a view was asked for with invalid arguments or from an unusable run."""


# -- loading a run directory -----------------------------------------------------------------
def load_run(directory: str | os.PathLike) -> SimulationResult:
    """Read a run's ``results.nc`` back as a result, with its path and transformation.

    The path and the transformation are rebuilt from the scenario text stored in
    ``results.nc`` (as ``coopgvf plot`` does); a file without scenario text gives a result
    whose ``path`` and ``transform`` are None.

    Raises
    ------
    coopgvf.io.OutputError
        If ``directory`` holds no ``results.nc``.
    coopgvf.errors.ScenarioError
        If the stored scenario text is no longer valid.
    """
    from coopgvf.io import read_results
    from coopgvf.result import SimulationResult
    from coopgvf.scenario import load_text

    directory = Path(directory)
    ds = read_results(directory)
    text = str(ds.attrs.get("scenario", ""))
    path = transform = None
    if text:
        system = load_text(text, source=f"{directory}/results.nc").build_system()
        path, transform = system.field.path, system.transform
    return SimulationResult.from_xarray(ds, path=path, transform=transform)


# -- what is drawn -------------------------------------------------------------------------------
def _check_positive(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise AnimationError(f"{name} must be a positive number, got {value!r}") from None
    if not (np.isfinite(number) and number > 0):
        raise AnimationError(f"{name} must be a positive number, got {value!r}")
    return number


#: Frames per second each format can play as asked, ``(lowest, highest)``. A GIF stores each
#: frame's delay in hundredths of a second, and viewers show delays below 2/100 s as 1/10 s:
#: so at most 50 fps (and at least 1/655.35, the longest delay; 1 fps is the floor here).
#: MP4 (H.264) plays any rate; above 240 fps no screen shows the frames.
FPS_RANGE: dict[str, tuple[float, float]] = {"gif": (1.0, 50.0), "mp4": (1.0, 240.0)}


def check_fps(fps: Any, fmt: str) -> float:
    """``fps`` as a float, refused outside :data:`FPS_RANGE` for ``fmt``.

    Examples
    --------
    >>> check_fps(20, "gif")
    20.0
    >>> check_fps(1e9, "gif")
    Traceback (most recent call last):
    ...
    coopgvf.animation.AnimationError: fps must be between 1 and 50 for a GIF, whose frame delays \
are whole hundredths of a second and play at 1/10 s below 2/100 s, got 1e+09
    """
    number = _check_positive("fps", fps)
    low, high = FPS_RANGE[fmt]
    if not low <= number <= high:
        why = (
            "whose frame delays are whole hundredths of a second and play at 1/10 s below "
            "2/100 s" if fmt == "gif" else "beyond what a screen shows"
        )
        raise AnimationError(
            f"fps must be between {low:g} and {high:g} for {'a GIF' if fmt == 'gif' else 'an MP4'}"
            f", {why}, got {number:g}"
        )
    return number


def frame_indices(
    result: SimulationResult, *, fps: float = 20, duration: float | None = None
) -> NDArray[np.intp]:
    """Indices into ``result.t`` of the frames of an animation at ``fps`` frames per second.

    The frames are spread evenly in time over the whole run (first and last samples
    included), each snapped to the nearest sample. There are
    ``min(len(t), round(fps * duration))`` of them, at least one; ``duration`` (seconds of
    video) defaults to the run's duration capped at :data:`MAX_VIDEO_SECONDS`.
    """
    fps = _check_positive("fps", fps)
    t = np.asarray(result.t, dtype=float)
    if len(t) == 0:
        raise AnimationError("the run has no samples to animate")
    span = float(t[-1] - t[0])
    if duration is None:
        duration = min(span, MAX_VIDEO_SECONDS)
        if duration <= 0:  # a single instant: one frame
            return np.zeros(1, dtype=np.intp)
    duration = _check_positive("duration", duration)
    n_frames = int(max(1, min(len(t), round(fps * duration))))
    if n_frames == 1:
        return np.zeros(1, dtype=np.intp)
    times = np.linspace(t[0], t[-1], n_frames)
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    left = right - 1
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right).astype(np.intp)


def _agent_colors(n_agents: int) -> list[Any]:
    """One distinct colour per agent (tab10, or a sampled colormap beyond ten agents)."""
    if n_agents <= 10:
        return list(matplotlib.colormaps["tab10"].colors[:n_agents])
    return list(matplotlib.colormaps["turbo"](np.linspace(0.05, 0.95, n_agents)))


def path_points(result: SimulationResult, samples: int = _PATH_SAMPLES) -> NDArray | None:
    """Points ``(samples, n)`` of the path in ``{P}``: one period if closed, else the range
    of ``theta`` the agents covered (None when the result carries no path)."""
    path = result.path
    if path is None:
        return None
    period = getattr(path, "period", None)
    if period is not None and np.isfinite(period) and period > 0:
        theta = np.linspace(0.0, float(period), samples)
    else:
        th = np.asarray(result.theta, dtype=float)
        th = th[np.isfinite(th)]
        if th.size == 0:
            return None
        lo, hi = float(th.min()), float(th.max())
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        theta = np.linspace(lo, hi, samples)
    return np.asarray(path.evaluate(theta), dtype=float).reshape(samples, -1)


def path_inertial(
    result: SimulationResult, points: NDArray | None, indices: NDArray[np.intp]
) -> NDArray | None:
    """The path ``points`` mapped into ``{I}`` at each sample of ``indices``:
    ``(len(indices), samples, n)``; NaN where the inverse transformation fails; None without
    a path or a transformation."""
    if points is None or result.transform is None:
        return None
    out = np.full((len(indices), *points.shape), np.nan)
    for j, k in enumerate(indices):
        try:
            out[j] = result.transform.inverse(points, result.target_state[k], float(result.t[k]))
        except (CoopGVFError, ArithmeticError, np.linalg.LinAlgError):
            continue
    return out


def heading_vectors(result: SimulationResult) -> NDArray[np.float64]:
    """Unit vectors ``(n_t, n)`` along the target's x axis in ``{I}`` (from its attitude)."""
    att = np.asarray(result.target_attitude, dtype=float)
    if result.dim == 2:
        psi = att[:, 0]
        return np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    roll, pitch, yaw = att[:, 0], att[:, 1], att[:, 2]
    del roll  # the body x axis of Rz(yaw) Ry(pitch) Rx(roll) does not depend on the roll
    return np.stack(
        [np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)], axis=-1
    )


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
    for a full redraw, but the frames are rendered by :meth:`_Scene.render` instead."""

    def draw_idle(self, *args, **kwargs) -> None:
        pass


def _even_size(figsize: tuple[float, float], dpi: float) -> tuple[float, float]:
    """``figsize`` rounded to an even number of pixels each way at ``dpi`` (for H.264)."""
    return tuple(max(2, 2 * round(v * dpi / 2)) / dpi for v in figsize)


class _Scene:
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
        self.colors = np.array([to_rgba(c) for c in _agent_colors(result.n_agents)])
        pts = path_points(result)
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


# -- writers -------------------------------------------------------------------------------------
def _palette(rgb: NDArray[np.uint8], exact: int = 24) -> NDArray[np.float64]:
    """255 palette colours ``(255, 3)`` for the image ``rgb (h, w, 3)``: median cut, with the
    ``exact`` most frequent colours (background, panes, grid, text) kept exactly."""
    from PIL import Image

    image = Image.fromarray(rgb, mode="RGB")
    quantized = image.quantize(255, method=Image.Quantize.MEDIANCUT)
    entries = np.array(quantized.getpalette()[: 3 * 255], dtype=float).reshape(-1, 3)
    entries = np.vstack([entries, np.zeros((255 - len(entries), 3))])
    common = sorted(image.getcolors(image.width * image.height) or [], reverse=True)
    taken: list[int] = []
    for _, color in common[:exact]:
        dist = np.sum((entries - np.asarray(color[:3], dtype=float)) ** 2, axis=1)
        dist[taken] = np.inf
        j = int(np.argmin(dist))
        entries[j] = color[:3]
        taken.append(j)
    return entries


class _Quantizer:
    """Maps RGB pixels to the index of their nearest palette entry (no dithering, so a pixel
    that does not change keeps its index from frame to frame), remembering the colours seen:
    the frames of a figure share a few hundred colours, each looked up once."""

    _UNKNOWN = 0xFFFF

    def __init__(self, entries: NDArray[np.float64]):
        self.entries = entries
        self._table = np.full(1 << 24, self._UNKNOWN, dtype=np.uint16)

    def __call__(self, rgb: NDArray[np.uint8]) -> NDArray[np.uint8]:
        key = rgb[..., 0].astype(np.uint32) << 16
        key |= rgb[..., 1].astype(np.uint32) << 8
        key |= rgb[..., 2]
        index = self._table[key]
        unknown = index == self._UNKNOWN
        if unknown.any():
            colors = np.unique(key[unknown])
            parts = np.stack([colors >> 16, (colors >> 8) & 255, colors & 255], axis=1)
            dist = np.sum((parts[:, None, :].astype(float) - self.entries[None]) ** 2, axis=2)
            self._table[colors] = np.argmin(dist, axis=1)
            index = self._table[key]
        return index.astype(np.uint8)


class _GifWriter(AbstractMovieWriter):
    """Frames from :meth:`_Scene.render` as palette images, saved by Pillow as one looping
    GIF (the format is given explicitly, so the file name needs no ``.gif`` suffix).

    Every frame is mapped onto one palette (made from a frame in the middle of the run,
    without dithering), so the pixels that stay still keep their values from frame to frame
    and Pillow stores each frame as the changed pixels of the rectangle that changed.
    """

    def __init__(self, scene: _Scene, fps: float):
        super().__init__(fps=fps)
        self._scene = scene
        self._frames: list[NDArray[np.uint8]] = []
        self._entries: NDArray[np.float64] | None = None
        self._quantizer: _Quantizer | None = None

    def _rgb(self) -> NDArray[np.uint8]:
        width, height = self._scene.pixel_size
        rgba = np.frombuffer(self._scene.render(), dtype=np.uint8)
        return rgba.reshape(height, width, 4)[..., :3]

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._frames = []
        scene = self._scene
        scene.update(len(scene.indices) // 2)
        self._entries = _palette(self._rgb())
        self._quantizer = _Quantizer(self._entries)

    def grab_frame(self, **savefig_kwargs):
        self._frames.append(self._quantizer(self._rgb()))

    def finish(self):
        from PIL import Image

        palette = self._entries.astype(np.uint8).ravel().tolist()
        frames = self._frames
        height, width = frames[0].shape

        def image(index: NDArray[np.uint8]):
            im = Image.frombytes("P", (width, height), index.tobytes())
            im.putpalette(palette)
            return im

        def rest():  # each frame handed over once, not kept twice
            frames.reverse()
            frames.pop()
            while frames:
                yield image(frames.pop())

        self._quantizer = None
        image(frames[0]).save(self.outfile, format="GIF", save_all=True, append_images=rest(),
                              duration=round(1000 / self.fps), loop=0, optimize=True)
        self._frames = []


class _Mp4Writer(FFMpegWriter):
    """ffmpeg through a pipe, fed with the frames of :meth:`_Scene.render`."""

    def __init__(self, scene: _Scene, fps: float):
        # "-f mp4": the temporary file name has no .mp4 suffix for ffmpeg to go by
        super().__init__(fps=fps, codec="h264",
                         extra_args=["-pix_fmt", "yuv420p", "-movflags", "+faststart",
                                     "-f", "mp4"])
        self._scene = scene

    def grab_frame(self, **savefig_kwargs):
        frame = self._scene.render()
        if self._scene.pixel_size != tuple(self.frame_size):
            raise AnimationError(
                f"frame of {self._scene.pixel_size} pixels, expected {tuple(self.frame_size)}"
            )
        self._proc.stdin.write(frame)


def animate(
    result: SimulationResult,
    path: str | os.PathLike,
    *,
    fmt: str = "gif",
    fps: float = 20,
    duration: float | None = None,
    dpi: float = 80,
    progress: Callable[[int, int], Any] | None = None,
    trail: float | None = None,
) -> Path:
    """Write an animation of ``result`` in ``{I}`` and ``{P}``, side by side.

    Parameters
    ----------
    result : SimulationResult
        The run (with ``path`` and ``transform`` to draw the path; without them only the
        robots and the target are drawn).
    path : str or os.PathLike
        The file to write (replaced atomically if it exists; its directory is created).
    fmt : {"gif", "mp4"}
        GIF (Pillow) or MP4 (H.264 by the ffmpeg of ``imageio-ffmpeg``).
    fps : float
        Frames per second of the video, within :data:`FPS_RANGE` (a GIF stores frame delays
        in hundredths of a second, so fps that divide 100 play exactly, and at most 50).
    duration : float, optional
        Seconds of video; by default the run's duration capped at 20 s (real time). The
        frame count is ``min(len(result.t), round(fps * duration))``.
    dpi : float
        Resolution: a 2-D frame is 4.8 inches high and as wide as the two panels' data need
        (7 to 14 inches), a 3-D one ``11 x 5.2`` inches; both rounded to even pixels.
    progress : callable, optional
        Called as ``progress(frame, n_frames)`` after each frame is drawn.
    trail : float, optional
        Length (s) of the fading trails; default a quarter of the run.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fmt = str(fmt).lower().lstrip(".")
    if fmt not in FORMATS:
        raise AnimationError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    fps = check_fps(fps, fmt)
    dpi = _check_positive("dpi", dpi)
    indices = frame_indices(result, fps=fps, duration=duration)
    t = np.asarray(result.t, dtype=float)
    span = float(t[-1] - t[0])
    trail = _check_positive("trail", trail) if trail is not None else max(span / 4, 1e-9)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)

    scene = _Scene(result, indices, trail, dpi)
    anim = FuncAnimation(scene.fig, scene.update, frames=len(indices), blit=False,
                         repeat=False, cache_frame_data=False)

    def callback(frame: int, total: int) -> None:
        if progress is not None:
            progress(frame + 1, total)

    def write(tmp: Path) -> None:
        rc: dict[str, Any] = {}
        if fmt == "mp4":
            import imageio_ffmpeg

            rc["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        with matplotlib.rc_context(rc):
            writer = _GifWriter(scene, fps) if fmt == "gif" else _Mp4Writer(scene, fps)
            anim.save(tmp, writer=writer, dpi=dpi, progress_callback=callback)

    try:
        return atomic_write(target, write)
    finally:
        scene.fig.clear()


# -- the command ---------------------------------------------------------------------------------
def _progress_bar(enabled: bool, label: str):
    """A rich progress bar over frames on stderr, or (None, None) when not enabled."""
    if not enabled:
        return None, None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=Console(stderr=True), transient=True)
    task = bar.add_task(label, total=None)

    def update(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return bar, update


def cli_main(args) -> int:
    """``coopgvf animate DIR [--format gif|mp4] [--fps N] [--out FILE]``."""
    fmt = str(getattr(args, "format", None) or "gif").lower()
    if fmt not in FORMATS:
        raise AnimationError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    try:
        fps = check_fps(getattr(args, "fps", 20), fmt)
    except AnimationError as err:
        raise AnimationError(f"--{err}") from None
    from coopgvf.rundir import check_output_path, write_managed

    directory = Path(args.directory)
    out = Path(args.out) if getattr(args, "out", None) else directory / f"animation.{fmt}"
    suffix = out.suffix.lower().lstrip(".")
    if suffix in FORMATS and suffix != fmt:
        raise AnimationError(
            f"--out {str(out)!r} has the suffix .{suffix} but the format is {fmt}; "
            f"pass --format {suffix}"
        )
    if out.is_dir():
        raise AnimationError(f"--out {str(out)!r} is a directory; give a file name")
    result = load_run(directory)
    check_output_path(out, kind="file")  # before any frame is drawn
    bar, update = _progress_bar(sys.stderr.isatty(), f"animating ({fmt})")
    start = time.perf_counter()
    if bar is not None:
        with bar:
            write_managed(out, lambda p: animate(result, p, fmt=fmt, fps=fps, progress=update))
    else:
        write_managed(out, lambda p: animate(result, p, fmt=fmt, fps=fps))
    written = out
    elapsed = time.perf_counter() - start
    print(f"animation written to {written} ({elapsed:.1f} s)")
    return 0
