"""The frames of an animation: which samples of a run, at which rate, and the checks.

Examples
--------
>>> check_fps(20, "gif")
20.0
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "FORMATS",
    "FPS_RANGE",
    "MAX_VIDEO_SECONDS",
    "AnimationError",
    "check_fps",
    "check_positive",
    "frame_indices",
]

#: Formats :func:`animate` writes.
FORMATS = ("gif", "mp4")

#: By default the video plays the run in real time, but never for longer than this (s).
MAX_VIDEO_SECONDS = 20.0

class AnimationError(CoopGVFError):
    """An animation or a view was asked for with invalid arguments or from an unusable run."""


def check_positive(name: str, value: Any) -> float:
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
    >>> check_fps(1e9, "gif")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coopgvf.outputs.animation.frames.AnimationError: fps must be between 1 and 50 for a GIF, whose \
frame delays are whole hundredths of a second and play at 1/10 s below 2/100 s, got 1e+09
    """
    number = check_positive("fps", fps)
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
    fps = check_positive("fps", fps)
    t = np.asarray(result.t, dtype=float)
    if len(t) == 0:
        raise AnimationError("the run has no samples to animate")
    span = float(t[-1] - t[0])
    if duration is None:
        duration = min(span, MAX_VIDEO_SECONDS)
        if duration <= 0:  # a single instant: one frame
            return np.zeros(1, dtype=np.intp)
    duration = check_positive("duration", duration)
    n_frames = int(max(1, min(len(t), round(fps * duration))))
    if n_frames == 1:
        return np.zeros(1, dtype=np.intp)
    times = np.linspace(t[0], t[-1], n_frames)
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    left = right - 1
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right).astype(np.intp)
