"""Writing and reading a run's data: ``results.nc``, ``summary.json``, ``scenario.toml``.

A run's files are written into a stage folder inside the output directory and switched in
together with the run's manifest (:class:`coopgvf.base.output_folder.Commit`), so the directory
holds
exactly the earlier run or exactly the new one, whatever happens while writing. Earlier
results are never overwritten silently, and ``force`` replaces only files coopgvf wrote
(see :func:`prepare_output`). Single files elsewhere are written with
:func:`coopgvf.base.atomic.atomic_write`.

This module writes data only: a run's figures are drawn by :mod:`coopgvf.outputs.figures.panels`
and written
with the data by :func:`coopgvf.outputs.saved_run.write_run_folder` (as the ``extra`` files of
:func:`write_results`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coopgvf.base.output_folder import (
    Commit,
    FolderLock,
    OutputError,
    check_replaceable,
    claim_folder,
    read_manifest,
    recover,
    release,
    settle,
)

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = [
    "RESULT_FILES",
    "OutputError",
    "check_declared",
    "prepare_output",
    "read_results",
    "write_results",
    "write_run_files",
]

#: The files a run writes at the top of its output directory.
RESULT_FILES = ("results.nc", "summary.json", "scenario.toml")
#: Variables every coopgvf ``results.nc`` holds (a NetCDF file without them is not a run's).
_RUN_VARIABLES = ("time", "position", "position_moving", "theta", "path_error",
                  "coordination_error", "field_norm", "target_position", "target_attitude",
                  "edge_tail", "edge_head", "edge_offset")


def _run_files(files: Sequence[str] = ()) -> list[str]:
    """Every name a run may write in its directory (relative paths), ``files`` included
    (``flight.mcap`` is ``coopgvf fly``'s)."""
    return [*RESULT_FILES, "communication.nc", "flight.mcap", *files]


def prepare_output(directory: str | os.PathLike, *, force: bool = False,
                   files: Sequence[str] = ()) -> Path:
    """Check and lock ``directory`` for a run, before the run computes anything.

    The directory is created (with its parents) and locked
    (:class:`coopgvf.base.output_folder.FolderLock`,
    released by :func:`write_results` or when the process ends); what a killed earlier
    command left there is finished or removed (:func:`coopgvf.base.output_folder.recover`).
    ``files``
    names (relative paths) the run will write besides its data (for example its figures,
    :data:`coopgvf.outputs.figures.panels.FIGURE_FILES`), checked as the data files are.

    Raises
    ------
    OutputError
        If the path is unusable (not UTF-8, a dangling link, a file, not writable), if
        another command holds the directory, if it holds earlier results and ``force`` is
        false, or, with ``force``, if a file the run would replace or remove was not written
        by coopgvf (no manifest lists it unchanged).
    """
    out = Path(directory)
    lock, manifest = claim_folder(out, "run")
    try:
        existing = [f for f in (*RESULT_FILES, "figures") if (out / f).exists()]
        if manifest is not None and not existing and manifest.files:
            existing = sorted(manifest.files)[:3]
        if existing and not force:
            raise OutputError(
                f"output directory {str(out)!r} already holds results ({', '.join(existing)}); "
                "choose another --out or pass --force to replace them"
            )
        # with or without force: a file the run would write is replaced only if coopgvf's
        # manifest lists it unchanged (and with force every listed file is replaced or removed)
        old = sorted(manifest.files) if manifest is not None and force else []
        check_replaceable(out, [*_run_files(files), *old], manifest)
    except BaseException:
        lock.release()
        raise
    return out


def write_results(
    result: SimulationResult,
    directory: str | os.PathLike,
    *,
    scenario_text: str = "",
    extra: Mapping[str, Callable[[Path], Any]] | None = None,
    files: Sequence[str] = (),
    precision: str = "float64",
) -> list[Path]:
    """Write ``results.nc``, ``summary.json``, ``scenario.toml`` and ``extra`` files.

    All are staged and committed together with the run's manifest, replacing the earlier run
    (if any) whole: its files that this run does not write again (figures, a message log)
    are removed. ``extra`` maps a file (or folder) name to a function writing it at the path
    given (:func:`coopgvf.outputs.saved_run.write_run_folder` passes the figures this way);
    ``files`` names the
    files they write, checked as in :func:`prepare_output` when the directory was not
    prepared.
    The directory should have been checked with :func:`prepare_output`, whose lock is
    released here. ``precision`` (``"float64"`` or ``"float32"``) is that of the swarm's
    time series in ``results.nc`` (:mod:`coopgvf.outputs.netcdf_encoding`). Returns the paths
    written.

    Raises
    ------
    OutputError
        If a file cannot be written (a full disk: the message names the file); the directory
        then holds the earlier run unchanged.
    """
    from coopgvf import __version__

    attrs = {"scenario": scenario_text, "coopgvf_version": __version__,
             "solver_status": result.status}
    summary = result.summary()
    summary["coopgvf_version"] = __version__
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"  # strict JSON
    writers: dict[str, Callable[[Path], Any]] = {
        "results.nc": lambda p: write_netcdf(result, p, attrs, precision=precision),
        "summary.json": lambda p: p.write_text(text)}
    if scenario_text:
        writers["scenario.toml"] = lambda p: p.write_text(scenario_text)
    writers.update(extra or {})
    return write_run_files(directory, writers, files=files)


def write_run_files(directory: str | os.PathLike, writers: Mapping[str, Callable[[Path], Any]],
                    *, files: Sequence[str] = ()) -> list[Path]:
    """Commit the files ``writers`` write (name to a function writing at the path given) as
    the run of ``directory``, replacing the earlier run whole (:func:`write_results`).

    When ``directory`` was not prepared (:func:`prepare_output`), it is locked and checked
    here: a file the run writes, or one it would remove, is replaced only if the folder's
    manifest lists it unchanged.

    Raises
    ------
    OutputError
        If a file is not coopgvf's to replace, or cannot be written; the directory then
        holds the earlier run unchanged.
    """
    out = Path(directory)
    prepared = FolderLock.held(out)
    lock = FolderLock(out)
    lock.acquire()
    try:
        if not prepared:
            recover(out)
            manifest = read_manifest(out)
            check_replaceable(out, [*_run_files(files), *writers,
                                    *(manifest.files if manifest else ())], manifest)
        with Commit(out, kind="run") as commit:
            for name, writer in writers.items():
                commit.write(name, writer)
            return commit.commit()
    finally:
        lock.release()
        release(out)


def _netcdf_attr(value):
    if isinstance(value, bool):
        return int(value)
    if value is None:
        return ""
    if isinstance(value, int | float | str):
        return value
    return str(value)


def write_netcdf(
    result: SimulationResult,
    path: str | os.PathLike,
    attrs: dict,
    *,
    precision: str = "float64",
) -> None:
    """Write ``result`` as NetCDF-4 with the layout of :meth:`SimulationResult.variables`.

    Chunks, checksums, compression and ``precision`` (``"float64"`` or ``"float32"`` for the
    swarm's time series) as :mod:`coopgvf.outputs.netcdf_encoding` says. Written with the netCDF4
    library
    directly (importing xarray, pandas and dask for one file would triple the start-up time
    of a small run); ``xarray.open_dataset`` reads it back.
    """
    import netCDF4
    import numpy as np

    from coopgvf.outputs.netcdf_encoding import variable_encoding, write_values

    coords, data, global_attrs = result.variables()
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for name, (dim, values, *rest) in coords.items():
            values = np.asarray(values)
            nc.createDimension(dim, len(values))
            kind, encoding = variable_encoding((dim,), values, precision)
            var = nc.createVariable(name, kind, (dim,), **encoding)
            if values.size:
                var[:] = values.astype(object) if kind is str else values
            for key, val in (rest[0] if rest else {}).items():
                var.setncattr(key, _netcdf_attr(val))
        for name, (dims, values, *rest) in data.items():
            values = np.asarray(values)
            kind, encoding = variable_encoding(tuple(dims), values, precision)
            var = nc.createVariable(name, kind, dims, **encoding)
            if values.size:
                write_values(var, values)
            for key, val in (rest[0] if rest else {}).items():
                var.setncattr(key, _netcdf_attr(val))
        for key, val in {**global_attrs, **attrs}.items():
            nc.setncattr(key, _netcdf_attr(val))


def read_results(directory: str | os.PathLike):
    """Read ``results.nc`` of a run directory back as an :class:`xarray.Dataset`.

    The folder is read as it is, and nothing in it is written
    (:func:`coopgvf.base.output_folder.settle`: a commit a killed command left half done is
    read through, once checked to be coopgvf's), the file is checked against the manifest
    and its header against the memory budget and a run's time (:func:`check_declared`)
    before any data is loaded.
    Every chunk is read, so HDF5 verifies the checksum of each (see
    :mod:`coopgvf.outputs.netcdf_encoding`).

    Raises
    ------
    OutputError
        If the directory holds no ``results.nc``, if it does not match the manifest, or if
        it is not a NetCDF file written by coopgvf, or if it is damaged (a chunk fails its
        checksum, the HDF5 structure is broken).
    """
    import xarray as xr

    path = settle(directory, "results.nc")  # read as it is: nothing is written or finished
    if not path.is_file():
        raise OutputError(
            f"{str(directory)!r} holds no results.nc (is it a run's --out directory?)"
        )
    shown = Path(directory) / "results.nc"
    check_declared(path, shown)
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
    except (OSError, ValueError, RuntimeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise OutputError(f"{str(shown)!r} cannot be read as NetCDF: {reason}") from err
    try:
        with ds:
            ds = ds.load()
    except (OSError, RuntimeError) as err:
        if isinstance(err, OSError) and err.errno is not None and err.errno > 0:
            raise  # a system error (permissions, I/O), reported as such
        raise OutputError(_damaged(shown, err)) from err
    return ds


def check_declared(path: Path, shown: Path | None = None) -> None:
    """Refuse a ``results.nc`` by its header, before any of its data is loaded.

    The file is opened lazily (netCDF4: the dimensions and variables only); refused are a
    file that is not NetCDF, one without a run's variables, one whose variables would take
    more than :data:`coopgvf.base.limits.MEMORY_BUDGET` bytes once loaded (a file may
    declare a million agents and hold no data), and one whose ``time`` is not finite and
    strictly increasing.

    Raises
    ------
    OutputError
        One line naming the file and the rule.
    """
    import netCDF4
    import numpy as np

    from coopgvf.base.limits import MEMORY_BUDGET

    shown = shown or path
    try:
        nc = netCDF4.Dataset(path, "r")
    except (OSError, ValueError, RuntimeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise OutputError(f"{str(shown)!r} cannot be read as NetCDF: {reason}") from err
    try:
        missing = [v for v in _RUN_VARIABLES if v not in nc.variables]
        if missing:
            raise OutputError(f"{str(shown)!r} is not the results of a coopgvf run (it has no "
                              f"variable {', '.join(repr(m) for m in missing[:3])})")
        declared = 0
        for var in nc.variables.values():
            size = 1
            for n in var.shape:
                size *= int(n)
            itemsize = var.dtype.itemsize if isinstance(var.dtype, np.dtype) else 8
            declared += size * max(int(itemsize), 1)
        if declared > MEMORY_BUDGET:
            dims = ", ".join(f"{k} = {len(v)}" for k, v in nc.dimensions.items())
            raise OutputError(
                f"{str(shown)!r} declares {declared / 2**30:.3g} GiB of data ({dims}), more "
                f"than the memory budget of {MEMORY_BUDGET / 2**30:.3g} GiB "
                "(coopgvf.base.limits.MEMORY_BUDGET); it is not loaded"
            )
        time = nc.variables["time"]
        if time.ndim != 1:
            raise OutputError(f"{str(shown)!r}: its time is not one-dimensional")
        try:
            t = np.ma.filled(np.asarray(time[:], dtype=float), np.nan)
        except (OSError, RuntimeError, ValueError) as err:
            raise OutputError(_damaged(shown, err)) from err
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise OutputError(f"{str(shown)!r}: its time is not finite and strictly "
                              "increasing, so it is not the results of a coopgvf run")
    finally:
        nc.close()


def _damaged(path: Path, err: BaseException) -> str:
    """The one line that refuses a damaged ``results.nc``."""
    reason = " ".join(str(getattr(err, "strerror", None) or err).split()) or type(err).__name__
    return (
        f"{str(path)!r} is damaged and cannot be read ({reason}: a chunk fails its checksum "
        "or the file's structure is broken); run the scenario again or restore the file"
    )
