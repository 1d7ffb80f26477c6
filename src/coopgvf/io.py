"""Writing and reading a run's outputs: ``results.nc``, ``summary.json``, ``scenario.toml``.

Every file is written to a temporary name in the same directory and moved onto its final
name with :func:`os.replace`, so an interrupted or failed run never leaves a half-written file
under the final name, and earlier results are never overwritten silently (see
:func:`prepare_output`).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.result import SimulationResult

__all__ = [
    "RESULT_FILES",
    "OutputError",
    "atomic_write",
    "prepare_output",
    "read_results",
    "write_results",
]

#: The files a run writes at the top of its output directory.
RESULT_FILES = ("results.nc", "summary.json", "scenario.toml")


class OutputError(CoopGVFError):
    """The output directory cannot be used (exists with results, not writable)."""


def prepare_output(directory: str | os.PathLike, *, force: bool = False) -> Path:
    """Create ``directory`` (and parents) and check that results may be written there.

    Raises
    ------
    OutputError
        If it holds earlier results and ``force`` is false, if it is a file, or if it is not
        writable.
    """
    out = Path(directory)
    try:  # probing can fail too, e.g. EACCES under /proc: refuse it as one clear error
        if out.exists() and not out.is_dir():
            raise OutputError(f"output path {str(out)!r} exists and is not a directory")
        existing = [f for f in (*RESULT_FILES, "figures") if (out / f).exists()]
    except OSError as err:
        raise OutputError(
            f"output directory {str(out)!r} cannot be used: {err.strerror or err}"
        ) from err
    if existing and not force:
        raise OutputError(
            f"output directory {str(out)!r} already holds results ({', '.join(existing)}); "
            "choose another --out or pass --force to replace them"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as err:
        raise OutputError(
            f"output directory {str(out)!r} is not writable: {err.strerror or err}"
        ) from err
    return out


def _file_mode() -> int:
    """The mode a newly created file gets under the current umask."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(target: str | os.PathLike, writer: Callable[[Path], Any]) -> Path:
    """Call ``writer(tmp_path)`` on a temporary file beside ``target``, then move it there.

    The temporary file gets the usual permissions (``mkstemp`` makes 0600 files) and is
    removed if ``writer`` fails or is interrupted, so ``target`` is either the old file or
    the complete new one.
    """
    target = Path(target)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".part")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, _file_mode())
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return target


def write_results(
    result: SimulationResult,
    directory: str | os.PathLike,
    *,
    scenario_text: str = "",
    figures: bool = True,
    precision: str = "float64",
) -> list[Path]:
    """Write ``results.nc``, ``summary.json``, ``scenario.toml`` and (optionally) figures.

    The directory must have been checked with :func:`prepare_output`. ``precision``
    (``"float64"`` or ``"float32"``) is that of the swarm's time series in ``results.nc``
    (:mod:`coopgvf.encoding`). Returns the paths written.
    """
    from coopgvf import __version__

    out = Path(directory)
    extra = {"scenario": scenario_text, "coopgvf_version": __version__,
             "solver_status": result.status}
    written = [atomic_write(out / "results.nc",
                            lambda p: write_netcdf(result, p, extra, precision=precision))]
    summary = result.summary()
    summary["coopgvf_version"] = __version__
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"  # strict JSON
    written.append(atomic_write(out / "summary.json", lambda p: p.write_text(text)))
    if scenario_text:
        written.append(atomic_write(out / "scenario.toml", lambda p: p.write_text(scenario_text)))
    _remove_stale_figures(out / "figures")  # an earlier run's figures would not match
    if figures:
        from coopgvf.plots import save_figures

        written.extend(save_figures(result, out / "figures"))
    return written


def _remove_stale_figures(directory: Path) -> None:
    """Delete the figure files (PNG, PDF) of an earlier run replaced with ``--force``."""
    if not directory.is_dir():
        return
    for old in directory.iterdir():
        if old.suffix in (".png", ".pdf") and old.is_file():
            old.unlink()
    if not any(directory.iterdir()):
        directory.rmdir()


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
    swarm's time series) as :mod:`coopgvf.encoding` says. Written with the netCDF4 library
    directly (importing xarray, pandas and dask for one file would triple the start-up time
    of a small run); ``xarray.open_dataset`` reads it back.
    """
    import netCDF4
    import numpy as np

    from coopgvf.encoding import variable_encoding, write_values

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

    Every chunk is read, so HDF5 verifies the checksum of each (see :mod:`coopgvf.encoding`).

    Raises
    ------
    OutputError
        If the directory holds no ``results.nc``, or if the file is damaged (a chunk fails
        its checksum, the HDF5 structure is broken).
    """
    import xarray as xr

    path = Path(directory) / "results.nc"
    if not path.is_file():
        raise OutputError(
            f"{str(directory)!r} holds no results.nc (is it a run's --out directory?)"
        )
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, RuntimeError) as err:
        if isinstance(err, OSError) and err.errno is not None and err.errno > 0:
            raise  # a system error (permissions, I/O), reported as such
        raise OutputError(_damaged(path, err)) from err


def _damaged(path: Path, err: BaseException) -> str:
    """The one line that refuses a damaged ``results.nc``."""
    reason = " ".join(str(getattr(err, "strerror", None) or err).split()) or type(err).__name__
    return (
        f"{str(path)!r} is damaged and cannot be read ({reason}: a chunk fails its checksum "
        "or the file's structure is broken); run the scenario again or restore the file"
    )
