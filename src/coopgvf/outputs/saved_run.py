"""A run's folder as a whole: written with its figures, read back as a result.

:mod:`coopgvf.outputs.run_data` writes and reads a run's data only and
:mod:`coopgvf.outputs.figures.panels` draws its
figures; this module puts the two together for the commands: :func:`prepare_run` and
:func:`write_run` write a run's folder (data and figures, committed together), and
:func:`load_run` reads a folder back as a :class:`~coopgvf.engine.result.SimulationResult` with its
path and transformation, as ``coopgvf plot``, ``animate``, ``view`` and ``export`` need it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coopgvf.outputs.figures.panels import DEFAULT_FORMATS, figure_files, save_figures
from coopgvf.outputs.run_data import prepare_output, read_results, write_results

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["Geometry", "prepare_run", "read_run_folder", "write_run_folder"]


def prepare_run(directory: str | os.PathLike, *, force: bool = False,
                figures: bool = True, formats: Sequence[str] = DEFAULT_FORMATS) -> Path:
    """:func:`coopgvf.outputs.run_data.prepare_output` for a run that writes its figures if
    ``figures``.

    With ``force``, the figure files the run would replace are checked too (with
    ``figures`` false they are not, and an earlier run's figures are removed only if
    coopgvf wrote them).
    """
    return prepare_output(directory, force=force,
                          files=figure_files(formats) if figures else ())


def write_run_folder(
    result: SimulationResult,
    directory: str | os.PathLike,
    *,
    scenario_text: str = "",
    figures: bool = True,
    extra: Mapping[str, Callable[[Path], Any]] | None = None,
    precision: str = "float64",
    formats: Sequence[str] = DEFAULT_FORMATS,
) -> list[Path]:
    """Write a run's folder: :func:`coopgvf.outputs.run_data.write_results` and, if ``figures``, the
    figures of :func:`coopgvf.outputs.figures.panels.save_figures` under ``figures/`` (in
    ``formats``), in one commit.

    Parameters and errors are those of :func:`coopgvf.outputs.run_data.write_results`; returns the
    paths
    written.
    """
    files = dict(extra or {})
    if figures:
        files["figures"] = lambda p: save_figures(result, p, formats=formats)
    return write_results(result, directory, scenario_text=scenario_text, extra=files,
                         files=figure_files(formats) if figures else (), precision=precision)


#: Rebuilds a run's path and transformation from the scenario text stored in its results
#: (arguments: the text, and where it comes from for messages).
Geometry = Callable[[str, str], tuple[Any, Any]]


def read_run_folder(directory: str | os.PathLike,
                    geometry: Geometry | None = None) -> SimulationResult:
    """Read a run's ``results.nc`` back as a result, with its path and transformation.

    The path and the transformation are rebuilt by ``geometry`` from the scenario text stored
    in ``results.nc``. Reading that text is the configuration layer's job, above this one, so
    the caller supplies it: :func:`coopgvf.scenario.runner.load_run` is this function with the
    scenario reader, and the commands get it from the CLI. Without ``geometry``, or for a file
    without scenario text, the result's ``path`` and ``transform`` are None.

    Raises
    ------
    coopgvf.outputs.run_data.OutputError
        If ``directory`` holds no ``results.nc``.
    coopgvf.errors.ScenarioError
        If the stored scenario text is no longer valid.
    """
    from coopgvf.engine.result import SimulationResult

    directory = Path(directory)
    ds = read_results(directory)
    text = str(ds.attrs.get("scenario", ""))
    path = transform = None
    if text and geometry is not None:
        path, transform = geometry(text, f"{directory}/results.nc")
    return SimulationResult.from_xarray(ds, path=path, transform=transform)
