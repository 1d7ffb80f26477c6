"""``coopgvf animate``: a saved run as a GIF or MP4, in ``{I}`` and ``{P}`` side by side.

The run's folder is read here (:func:`coopgvf.scenario.runner.load_run`, which rebuilds the
path and the transformation from the stored scenario) and the result handed to
:func:`coopgvf.outputs.animation.animate`.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf animate`` and its arguments."""
    a = subparsers.add_parser("animate", help="animate a saved run in {I} and {P}")
    a.add_argument("directory", metavar="DIR", help="output directory of a run")
    a.add_argument("--format", choices=("gif", "mp4"), default="gif",
                   help="GIF (no ffmpeg needed) or MP4 (packaged ffmpeg)")
    a.add_argument("--fps", type=float, default=20,
                   help="frames per second of the video (GIF: 1 to 50, MP4: 1 to 240)")
    a.add_argument("--out", metavar="FILE", help="file to write (default DIR/animation.FORMAT)")


def _progress_bar(enabled: bool, label: str):
    """A progress bar over frames (:func:`coopgvf.outputs.presentation.progress_bar`) and its
    callback,
    or (None, None) when not enabled."""
    if not enabled:
        return None, None
    from coopgvf.outputs.presentation import progress_bar

    bar = progress_bar(label, count=True)
    task = bar.add_task(label, total=None)

    def update(done: int, total: int) -> None:
        bar.update(task, completed=done, total=total)

    return bar, update


def run(args: argparse.Namespace) -> int:
    """``coopgvf animate DIR [--format gif|mp4] [--fps N] [--out FILE]``."""
    from coopgvf.outputs.animation import FORMATS, AnimationError, animate, check_fps

    fmt = str(getattr(args, "format", None) or "gif").lower()
    if fmt not in FORMATS:
        raise AnimationError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    try:
        fps = check_fps(getattr(args, "fps", 20), fmt)
    except AnimationError as err:
        raise AnimationError(f"--{err}") from None
    from coopgvf.base.output_folder import check_output_path, check_target, write_managed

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
    from coopgvf.scenario.runner import load_run

    check_output_path(out, kind="file")  # before any frame is drawn
    check_target(out)  # a file coopgvf did not write is refused before the run is read
    result = load_run(directory)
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
