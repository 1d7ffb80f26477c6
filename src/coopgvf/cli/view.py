"""``coopgvf view``: a saved run as one offline, interactive HTML page (plotly.js inside).

The run's folder is read here (:func:`coopgvf.scenario.runner.load_run`, which rebuilds the
path and the transformation from the stored scenario) and the result handed to
:func:`coopgvf.outputs.view.write_view`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf view`` and its arguments."""
    w = subparsers.add_parser("view",
                              help="write an interactive view of a run (plotly) as one offline "
                                   "HTML file")
    w.add_argument("directory", metavar="DIR", help="output directory of a run")
    w.add_argument("--out", metavar="FILE", help="file to write (default DIR/view.html)")


def run(args: argparse.Namespace) -> int:
    """``coopgvf view DIR [--out FILE]``."""
    from coopgvf.outputs.animation import AnimationError
    from coopgvf.outputs.view import write_view

    directory = Path(args.directory)
    out = Path(args.out) if getattr(args, "out", None) else directory / "view.html"
    if out.is_dir():
        raise AnimationError(f"--out {str(out)!r} is a directory; give a file name")
    from coopgvf.base.output_folder import check_output_path, check_target, write_managed
    from coopgvf.scenario.runner import load_run

    check_output_path(out, kind="file")
    check_target(out)  # a file coopgvf did not write is refused before the run is read
    result = load_run(directory)
    written = write_managed(out, lambda p: write_view(result, out=p))
    print(f"view written to {written}")
    return 0
