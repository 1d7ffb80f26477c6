"""Exports of a run to the formats of other tools: ``coopgvf export RUN_DIR --format mcap``.

:func:`export_result` writes a run read from its directory (a
:class:`~coopgvf.engine.result.SimulationResult`, with the path and the transformation if the
caller rebuilt them; ``coopgvf export`` reads it with :func:`coopgvf.scenario.runner.load_run`)
in a format other tools open; :func:`export_run` reads the directory itself (without the
path). The one format so far is ``mcap``: a ROS 2 log of standard messages that Foxglove Studio
and the ROS 2 tools open (:mod:`coopgvf.outputs.export.mcap`, which :func:`write_mcap` also offers
to
code that holds a :class:`~coopgvf.engine.result.SimulationResult`, such as a flight's logger).

The default output is ``RUN_DIR/run.mcap``. An existing file is replaced only with
``force=True`` and only if coopgvf wrote it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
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
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "DEFAULT_NAMES",
    "FORMATS",
    "ExportError",
    "check_export",
    "export_result",
    "export_run",
    "parse_start",
    "reading_run",
    "write_mcap",
    "written_by_coopgvf",
]

#: Formats :func:`export_result` writes.
FORMATS = ("mcap",)
#: File name written in the run directory when no output is given, per format.
DEFAULT_NAMES = {"mcap": "run.mcap"}


def check_export(directory: str | os.PathLike, fmt: str = "mcap") -> Path:
    """``directory`` as a path, once ``fmt`` is a known format and ``directory`` a directory.

    Raises
    ------
    ExportError
        If the format is unknown or ``directory`` is not a directory.
    """
    if fmt not in FORMATS:
        raise ExportError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    directory = Path(directory)
    if not directory.is_dir():
        raise ExportError(f"{str(directory)!r} is not a directory (give a run's --out directory)")
    return directory


@contextlib.contextmanager
def reading_run(directory: str | os.PathLike) -> Iterator[None]:
    """Around reading the run in ``directory``: its errors as one :class:`ExportError`.

    Raises
    ------
    ExportError
        If ``directory`` holds no coopgvf run (no ``results.nc``, or a NetCDF file of
        something else); an invalid stored scenario keeps its own error.
    """
    from coopgvf.errors import CoopGVFError
    from coopgvf.outputs.run_data import OutputError

    try:
        yield
    except OutputError as err:
        raise ExportError(str(err)) from None
    except CoopGVFError:  # e.g. the stored scenario text is no longer valid: its own message
        raise
    except (KeyError, ValueError, TypeError) as err:  # a NetCDF file of something else
        raise ExportError(
            f"{str(Path(directory) / 'results.nc')!r} is not a coopgvf run's results "
            f"({type(err).__name__}: {err})"
        ) from None


def export_result(
    result: SimulationResult,
    directory: str | os.PathLike,
    fmt: str = "mcap",
    out: str | os.PathLike | None = None,
    *,
    force: bool = False,
    start_ns: int = 0,
    path_rate: float = DEFAULT_PATH_RATE,
) -> Path:
    """Write ``result``, the run saved in ``directory``, as ``fmt`` to ``out`` (default
    ``directory/run.mcap``); returns the file written.

    With ``result.path`` (a result read by :func:`coopgvf.scenario.runner.load_run`) the log
    holds the ``nav_msgs/Path`` of the moving path; without it, not.

    Raises
    ------
    ExportError
        If the output may not be written (see :func:`write_mcap`).
    """
    directory = Path(directory)
    target = Path(out) if out is not None else directory / DEFAULT_NAMES[fmt]
    return write_mcap(result, target, start_ns=start_ns, path_rate=path_rate, force=force,
                      source=str(directory / "results.nc"))


def export_run(
    directory: str | os.PathLike,
    fmt: str = "mcap",
    out: str | os.PathLike | None = None,
    *,
    force: bool = False,
    start_ns: int = 0,
    path_rate: float = DEFAULT_PATH_RATE,
) -> Path:
    """Write the run saved in ``directory`` as ``fmt`` to ``out`` (default
    ``directory/run.mcap``); returns the file written.

    The run is read without its path and transformation (rebuilding them needs the scenario
    reader, above this layer), so the log has no ``nav_msgs/Path`` of the moving path; read
    the run with :func:`coopgvf.scenario.runner.load_run` and call :func:`export_result` for
    that, as ``coopgvf export`` does.

    Raises
    ------
    ExportError
        If the format is unknown, ``directory`` holds no coopgvf run, or the output may not be
        written (see :func:`write_mcap`).
    """
    from coopgvf.outputs.saved_run import read_run_folder

    directory = check_export(directory, fmt)
    with reading_run(directory):
        result = read_run_folder(directory)
    return export_result(result, directory, fmt, out, force=force, start_ns=start_ns,
                         path_rate=path_rate)
