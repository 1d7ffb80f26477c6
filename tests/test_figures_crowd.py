"""Figures for any number of agents: capped legends, a swarm's spread, formats, one layout."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.layout_engine import ConstrainedLayoutEngine

from coopgvf.cli import main
from coopgvf.outputs.figures.crowd import (
    LEGEND_NAMED,
    SWARM_THRESHOLD,
    SWARM_TRAJECTORIES,
    sample_others,
    worst,
)
from coopgvf.outputs.figures.panels import (
    check_formats,
    figure_files,
    plot_coordination_errors,
    plot_moving,
    plot_path_errors,
    plot_summary,
    save_figures,
)
from coopgvf.scenario import load_scenario
from coopgvf.scenario.runner import run


@pytest.fixture(scope="module")
def ring():
    """ring-2d with 12 and with 100 agents, 2 s."""
    return {n: run(load_scenario("ring-2d", [f"ring.agents={n}", "t_end=2"])) for n in (12, 100)}


def _legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=False, width=32)),
                min_size=0, max_size=40), st.integers(0, 45))
def test_worst_is_the_largest_first_and_nan_counts_as_largest(values, k):
    v = np.array(values, dtype=float)
    got = worst(v, k)
    assert len(got) == min(k, len(v)) and len(set(got.tolist())) == len(got)
    key = np.where(np.isnan(v), np.inf, v)
    if len(got):
        assert np.all(key[got][:-1] >= key[got][1:])  # largest first
        rest = np.setdiff1d(np.arange(len(v)), got)
        assert rest.size == 0 or key[rest].max() <= key[got].min()


@given(st.integers(0, 300), st.data())
def test_sample_others_leaves_out_the_named_and_is_bounded(n, data):
    named = data.draw(st.lists(st.integers(0, max(n - 1, 0)), max_size=8, unique=True)) if n else []
    most = data.draw(st.integers(0, 50))
    got = sample_others(n, named, most)
    assert len(got) == min(most, n - len(named)) and not set(got.tolist()) & set(named)
    assert len(set(got.tolist())) == len(got) and all(0 <= i < n for i in got)


def test_twelve_agents_get_a_line_each_and_a_capped_legend(ring):
    r = ring[12]
    ax = plot_path_errors(r)
    assert len(ax.get_lines()) == 12
    texts = _legend_texts(ax)
    worst_agent = int(np.argmax(r.path_error[-1])) + 1
    assert texts[0] == f"agent {worst_agent}"  # the worst first
    assert len(texts) == LEGEND_NAMED + 1 and texts[-1] == f"{12 - LEGEND_NAMED} other agents"


def test_a_swarm_is_drawn_as_its_spread_and_its_worst(ring):
    r = ring[100]
    assert r.n_agents > SWARM_THRESHOLD
    ax = plot_path_errors(r)
    texts = _legend_texts(ax)
    assert texts[:3] == ["min-max over 100 agents", "10-90 %", "median"]
    assert texts[3] == f"agent {int(np.argmax(r.path_error[-1])) + 1}"
    assert len(ax.get_lines()) == 1 + LEGEND_NAMED  # the median and the worst, not 100 lines
    median = ax.get_lines()[0].get_ydata()
    assert np.allclose(median, np.maximum(np.median(r.path_error, axis=1), 1e-16))
    ax = plot_coordination_errors(r)
    assert len(_legend_texts(ax)) == 3 + LEGEND_NAMED
    worst_edge = r.edge_labels[int(np.argmax(np.abs(r.coordination_error[-1])))]
    assert _legend_texts(ax)[3] == f"edge {worst_edge}"
    ax = plot_moving(r)
    assert len(ax.get_lines()) <= 1 + LEGEND_NAMED  # the path and the worst agents
    assert f"{100 - LEGEND_NAMED} other agents ({SWARM_TRAJECTORIES} drawn)" in _legend_texts(ax)


@pytest.mark.slow
def test_swarm_summary_has_short_legends_and_no_layout_warning(ring, tmp_path):
    # warnings are errors in the tests: a constrained-layout warning fails this test
    fig = plot_summary(ring[100])
    for ax in fig.axes:
        assert len(_legend_texts(ax)) <= 12
    files = save_figures(ring[100], tmp_path)
    assert [p.suffix for p in files] == [".png"] * 5


@pytest.mark.slow
def test_each_figure_is_laid_out_once_whatever_the_formats(ring, tmp_path, monkeypatch):
    calls = []
    original = ConstrainedLayoutEngine.execute

    def counting(self, fig):
        calls.append(fig)
        return original(self, fig)

    monkeypatch.setattr(ConstrainedLayoutEngine, "execute", counting)
    files = save_figures(ring[12], tmp_path, formats="png,pdf,svg")
    assert len(files) == 15 and len(calls) == 5 and len(set(map(id, calls))) == 5


def test_formats_are_checked_and_listed():
    assert check_formats(["SVG", "png", ".svg"]) == ("svg", "png")
    assert figure_files("pdf")[0] == "figures/summary.pdf" and len(figure_files()) == 5
    for bad in ("", "png,", "bmpx", "png,tiff2"):
        with pytest.raises(ValueError, match="formats must be"):
            check_formats(bad)


@pytest.mark.slow
def test_cli_formats_on_run_and_plot(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", "paper-2d", "--set", "t_end=1", "--out", str(out), "--quiet",
                 "--formats", "svg"]) == 0
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(
        f.split("/")[1] for f in figure_files("svg"))
    assert main(["plot", str(out), "--formats", "png,pdf"]) == 0
    names = {p.name for p in (out / "figures").iterdir()}
    assert "summary.pdf" in names and "summary.png" in names and "summary.svg" not in names
    capsys.readouterr()
    assert main(["run", "paper-2d", "--out", str(tmp_path / "x"), "--formats", "png,bmpx"]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--formats" in err[0] and "bmpx" in err[0]
    assert not (tmp_path / "x").exists()  # refused before the run
