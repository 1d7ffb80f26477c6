"""Exports of a run to the formats of other tools: ``coopgvf export RUN_DIR --format mcap``.

:func:`export_run` reads a run directory (its ``results.nc``, with the path and the
transformation rebuilt from the scenario text it stores) and writes it in a format other tools
open. The one format so far is ``mcap``: a ROS 2 log of standard messages that Foxglove Studio
and the ROS 2 tools open (:mod:`coopgvf.outputs.export.mcap`, which :func:`write_mcap` also offers
to
code that holds a :class:`~coopgvf.engine.result.SimulationResult`, such as a flight's logger).

The default output is ``RUN_DIR/run.mcap``. An existing file is replaced only with
``force=True`` and only if coopgvf wrote it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from coopgvf.outputs.export.mcap import (
    DEFAULT_PATH_RATE,
    ExportError,
    parse_start,
    write_mcap,
    written_by_coopgvf,
)

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.outputs.saved_run import Geometry

__all__ = [
    "DEFAULT_NAMES",
    "FORMATS",
    "ExportError",
    "cli_main",
    "export_run",
    "parse_start",
    "write_mcap",
    "written_by_coopgvf",
]

#: Formats :func:`export_run` writes.
FORMATS = ("mcap",)
#: File name written in the run directory when no output is given, per format.
DEFAULT_NAMES = {"mcap": "run.mcap"}


def export_run(
    directory: str | os.PathLike,
    fmt: str = "mcap",
    out: str | os.PathLike | None = None,
    *,
    force: bool = False,
    start_ns: int = 0,
    path_rate: float = DEFAULT_PATH_RATE,
    geometry: Geometry | None = None,
) -> Path:
    """Write the run saved in ``directory`` as ``fmt`` to ``out`` (default
    ``directory/run.mcap``); returns the file written.

    ``geometry`` rebuilds the run's path and transformation from its stored scenario
    (:func:`coopgvf.outputs.saved_run.read_run_folder`; :func:`coopgvf.scenario.runner.geometry` is
    the scenario reader,
    which the CLI passes); without it the log has no ``nav_msgs/Path`` of the moving path.

    Raises
    ------
    ExportError
        If the format is unknown, ``directory`` holds no coopgvf run, or the output may not be
        written (see :func:`write_mcap`).
    """
    from coopgvf.errors import CoopGVFError
    from coopgvf.outputs.run_data import OutputError
    from coopgvf.outputs.saved_run import read_run_folder

    if fmt not in FORMATS:
        raise ExportError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    directory = Path(directory)
    if not directory.is_dir():
        raise ExportError(f"{str(directory)!r} is not a directory (give a run's --out directory)")
    try:
        result = read_run_folder(directory, geometry)
    except OutputError as err:
        raise ExportError(str(err)) from None
    except CoopGVFError:  # e.g. the stored scenario text is no longer valid: its own message
        raise
    except (KeyError, ValueError, TypeError) as err:  # a NetCDF file of something else
        raise ExportError(
            f"{str(directory / 'results.nc')!r} is not a coopgvf run's results "
            f"({type(err).__name__}: {err})"
        ) from None
    target = Path(out) if out is not None else directory / DEFAULT_NAMES[fmt]
    return write_mcap(result, target, start_ns=start_ns, path_rate=path_rate, force=force,
                      source=str(directory / "results.nc"))


def cli_main(args, *, geometry: Geometry | None = None) -> int:
    """``coopgvf export RUN_DIR [--format mcap] [--out FILE] [--force] [--start T]
    [--path-rate HZ]``."""
    start = getattr(args, "start", None)
    written = export_run(
        args.directory,
        str(getattr(args, "format", None) or "mcap"),
        getattr(args, "out", None),
        force=bool(getattr(args, "force", False)),
        start_ns=parse_start(start) if start is not None else 0,
        path_rate=float(getattr(args, "path_rate", DEFAULT_PATH_RATE)),
        geometry=geometry,
    )
    print(f"{written} written ({written.stat().st_size / 1e6:.2f} MB)")
    return 0
