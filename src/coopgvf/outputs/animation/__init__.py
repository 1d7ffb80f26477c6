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
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.animation import FuncAnimation

from coopgvf.base.atomic import atomic_write
from coopgvf.outputs.animation.frames import (
    FORMATS,
    FPS_RANGE,
    MAX_VIDEO_SECONDS,
    AnimationError,
    check_fps,
    check_positive,
    frame_indices,
)
from coopgvf.outputs.animation.scene import Scene
from coopgvf.outputs.animation.writers import GifWriter, Mp4Writer

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "FORMATS",
    "FPS_RANGE",
    "MAX_VIDEO_SECONDS",
    "AnimationError",
    "animate",
    "check_fps",
    "frame_indices",
]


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
    dpi = check_positive("dpi", dpi)
    indices = frame_indices(result, fps=fps, duration=duration)
    t = np.asarray(result.t, dtype=float)
    span = float(t[-1] - t[0])
    trail = check_positive("trail", trail) if trail is not None else max(span / 4, 1e-9)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)

    ffmpeg = None
    if fmt == "mp4":  # before any figure: a missing video extra is then its one line alone
        import imageio_ffmpeg

        ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    scene = Scene(result, indices, trail, dpi)
    anim = FuncAnimation(scene.fig, scene.update, frames=len(indices), blit=False,
                         repeat=False, cache_frame_data=False)

    def callback(frame: int, total: int) -> None:
        if progress is not None:
            progress(frame + 1, total)

    def write(tmp: Path) -> None:
        rc: dict[str, Any] = {}
        if ffmpeg is not None:
            rc["animation.ffmpeg_path"] = ffmpeg
        with matplotlib.rc_context(rc):
            writer = GifWriter(scene, fps) if fmt == "gif" else Mp4Writer(scene, fps)
            anim.save(tmp, writer=writer, dpi=dpi, progress_callback=callback)

    try:
        return atomic_write(target, write)
    finally:
        scene.fig.clear()
