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
) -> list[Path]:
    """Write ``results.nc``, ``summary.json``, ``scenario.toml`` and (optionally) figures.

    The directory must have been checked with :func:`prepare_output`. Returns the paths
    written.
    """
    from coopgvf import __version__

    out = Path(directory)
    ds = result.to_xarray()
    ds.attrs["scenario"] = scenario_text
    ds.attrs["coopgvf_version"] = __version__
    ds.attrs["solver_status"] = result.status
    written = [
        atomic_write(out / "results.nc", lambda p: ds.to_netcdf(p, engine="netcdf4")),
    ]
    summary = result.summary()
    summary["coopgvf_version"] = __version__
    text = json.dumps(summary, indent=2) + "\n"
    written.append(atomic_write(out / "summary.json", lambda p: p.write_text(text)))
    if scenario_text:
        written.append(atomic_write(out / "scenario.toml", lambda p: p.write_text(scenario_text)))
    if figures:
        from coopgvf.plots import save_figures

        written.extend(save_figures(result, out / "figures"))
    return written


def read_results(directory: str | os.PathLike):
    """Read ``results.nc`` of a run directory back as an :class:`xarray.Dataset`.

    Raises
    ------
    OutputError
        If the directory holds no ``results.nc``.
    """
    import xarray as xr

    path = Path(directory) / "results.nc"
    if not path.is_file():
        raise OutputError(
            f"{str(directory)!r} holds no results.nc (is it a run's --out directory?)"
        )
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()
