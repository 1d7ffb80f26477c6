"""A run's folder as a whole: written with its figures, read back as a result.

:mod:`coopgvf.io` writes and reads a run's data only and :mod:`coopgvf.plots` draws its
figures; this module puts the two together for the commands: :func:`prepare_run` and
:func:`write_run` write a run's folder (data and figures, committed together), and
:func:`load_run` reads a folder back as a :class:`~coopgvf.result.SimulationResult` with its
path and transformation, as ``coopgvf plot``, ``animate``, ``view`` and ``export`` need it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coopgvf.io import prepare_output, read_results, write_results
from coopgvf.plots import FIGURE_FILES, save_figures

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.result import SimulationResult

__all__ = ["load_run", "prepare_run", "write_run"]


def prepare_run(directory: str | os.PathLike, *, force: bool = False,
                figures: bool = True) -> Path:
    """:func:`coopgvf.io.prepare_output` for a run that writes its figures if ``figures``.

    With ``force``, the figure files the run would replace are checked too (with
    ``figures`` false they are not, and an earlier run's figures are removed only if
    coopgvf wrote them).
    """
    return prepare_output(directory, force=force, files=FIGURE_FILES if figures else ())


def write_run(
    result: SimulationResult,
    directory: str | os.PathLike,
    *,
    scenario_text: str = "",
    figures: bool = True,
    extra: Mapping[str, Callable[[Path], Any]] | None = None,
    precision: str = "float64",
) -> list[Path]:
    """Write a run's folder: :func:`coopgvf.io.write_results` and, if ``figures``, the
    figures of :func:`coopgvf.plots.save_figures` under ``figures/``, in one commit.

    Parameters and errors are those of :func:`coopgvf.io.write_results`; returns the paths
    written.
    """
    files = dict(extra or {})
    if figures:
        files["figures"] = lambda p: save_figures(result, p)
    return write_results(result, directory, scenario_text=scenario_text, extra=files,
                         files=FIGURE_FILES if figures else (), precision=precision)


def load_run(directory: str | os.PathLike) -> SimulationResult:
    """Read a run's ``results.nc`` back as a result, with its path and transformation.

    The path and the transformation are rebuilt from the scenario text stored in
    ``results.nc`` (as ``coopgvf plot`` does); a file without scenario text gives a result
    whose ``path`` and ``transform`` are None.

    Raises
    ------
    coopgvf.io.OutputError
        If ``directory`` holds no ``results.nc``.
    coopgvf.errors.ScenarioError
        If the stored scenario text is no longer valid.
    """
    from coopgvf.result import SimulationResult
    from coopgvf.scenario import load_text

    directory = Path(directory)
    ds = read_results(directory)
    text = str(ds.attrs.get("scenario", ""))
    path = transform = None
    if text:
        system = load_text(text, source=f"{directory}/results.nc").build_system()
        path, transform = system.field.path, system.transform
    return SimulationResult.from_xarray(ds, path=path, transform=transform)
