"""``coopgvf export``: a saved run as a ROS 2 log (MCAP) for Foxglove.

The run's folder is read here (:func:`coopgvf.scenario.runner.load_run`, which rebuilds the
path and the transformation from the stored scenario) and the result handed to
:func:`coopgvf.outputs.export.export_result`.
"""

from __future__ import annotations

import argparse

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf export`` and its arguments."""
    ex = subparsers.add_parser("export",
                               help="write a saved run as a ROS 2 log (MCAP) for Foxglove")
    ex.add_argument("directory", metavar="RUN_DIR", help="output directory of a run")
    ex.add_argument("--format", choices=("mcap",), default="mcap", help="the file format")
    ex.add_argument("--out", metavar="FILE", help="file to write (default RUN_DIR/run.mcap)")
    ex.add_argument("--force", action="store_true", help="replace a file coopgvf exported")
    ex.add_argument("--start", metavar="T0", help="Unix time of t = 0: seconds or an ISO 8601 "
                    "date with its UTC offset (default 0: 1970-01-01T00:00:00Z)")
    ex.add_argument("--path-rate", type=float, default=10.0, metavar="HZ",
                    help="paths published per second of run time; 0: every output time")


def run(args: argparse.Namespace) -> int:
    """``coopgvf export RUN_DIR [--format mcap] [--out FILE] [--force] [--start T]
    [--path-rate HZ]``."""
    from coopgvf.outputs.export import check_export, export_result, parse_start, reading_run
    from coopgvf.outputs.export.mcap import DEFAULT_PATH_RATE

    start = getattr(args, "start", None)
    fmt = str(getattr(args, "format", None) or "mcap")
    out = getattr(args, "out", None)
    force = bool(getattr(args, "force", False))
    start_ns = parse_start(start) if start is not None else 0
    path_rate = float(getattr(args, "path_rate", DEFAULT_PATH_RATE))
    directory = check_export(args.directory, fmt)
    from coopgvf.scenario.runner import load_run

    with reading_run(directory):
        result = load_run(directory)
    written = export_result(result, directory, fmt, out, force=force, start_ns=start_ns,
                            path_rate=path_rate)
    print(f"{written} written ({written.stat().st_size / 1e6:.2f} MB)")
    return 0
