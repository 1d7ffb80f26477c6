"""A run's folder: io writes the data only, runs adds the figures; the outputs import no cycle."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from conftest import paper2d_system
from coopgvf import simulate
from coopgvf.outputs.figures.panels import FIGURE_FILES
from coopgvf.outputs.run_data import OutputError, prepare_output, write_results
from coopgvf.outputs.saved_run import prepare_run, read_run_folder, write_run_folder

SRC = Path(__file__).resolve().parents[1] / "src" / "coopgvf"


@pytest.fixture(scope="module")
def result():
    return simulate(paper2d_system(), 0.5, output_interval=0.05)


def _manifest(directory: Path) -> dict:
    return json.loads((directory / ".coopgvf-manifest.json").read_text())["files"]


def test_io_writes_the_data_only(result, tmp_path):
    written = write_results(result, prepare_output(tmp_path / "r"), scenario_text="")
    assert sorted(p.name for p in written) == ["results.nc", "summary.json"]
    assert not (tmp_path / "r" / "figures").exists()


@pytest.mark.slow  # draws the figures
def test_write_run_commits_data_and_figures_together(result, tmp_path):
    out = prepare_run(tmp_path / "r")
    write_run_folder(result, out)
    files = _manifest(out)
    assert set(FIGURE_FILES) <= set(files) and "results.nc" in files
    assert all((out / name).is_file() for name in FIGURE_FILES)
    assert read_run_folder(out).n_agents == result.n_agents
    # a run without figures replaces the earlier one whole: coopgvf's figures go
    write_run_folder(result, prepare_run(out, force=True, figures=False), figures=False)
    assert not (out / "figures").exists() and not any(n.startswith("figures/")
                                                      for n in _manifest(out))


def test_prepare_run_checks_the_figure_files_it_would_replace(result, tmp_path):
    out = tmp_path / "r"
    write_run_folder(result, prepare_run(out, figures=False), figures=False)
    mine = out / "figures" / "summary.png"
    mine.parent.mkdir()
    mine.write_bytes(b"not coopgvf's")
    with pytest.raises(OutputError, match=r"summary\.png.* was not written by coopgvf"):
        prepare_run(out, force=True)
    prepare_run(out, force=True, figures=False)  # no figure is replaced: accepted
    write_run_folder(result, out, figures=False)
    assert mine.read_bytes() == b"not coopgvf's"


def _imports(module: Path) -> set[str]:
    """Every module ``module`` imports, at any level (function bodies included)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(module.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize(("module", "forbidden"), [
    ("outputs/run_data.py", {"coopgvf.outputs.figures.panels", "coopgvf.outputs.animation",
                             "coopgvf.outputs.view", "coopgvf.outputs.saved_run"}),
    ("outputs/figures/panels.py", {"coopgvf.outputs.run_data", "coopgvf.outputs.saved_run",
                                   "coopgvf.outputs.animation", "coopgvf.outputs.view"}),
    ("outputs/presentation.py", {"coopgvf.outputs.run_data", "coopgvf.outputs.figures.panels",
                                 "coopgvf.outputs.animation", "coopgvf.outputs.view"}),
    ("base/atomic.py", {"coopgvf.outputs.run_data", "coopgvf.base.output_folder",
                        "coopgvf.outputs.figures.panels"}),
    ("engine/result.py", {"coopgvf.outputs.run_data", "coopgvf.outputs.figures.panels",
                          "coopgvf.outputs.animation", "coopgvf.outputs.view",
                          "coopgvf.outputs.saved_run", "coopgvf.outputs.presentation"}),
])
def test_no_import_against_the_layers(module, forbidden):
    assert not _imports(SRC / module) & forbidden
