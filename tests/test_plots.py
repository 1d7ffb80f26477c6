"""The paper's four panels: what is drawn, the files written, and the awkward results."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D

from conftest import paper2d_system, paper3d_system
from coopgvf import Line, simulate
from coopgvf.outputs.figures.panels import (
    PANEL_NAMES,
    PATH_ERROR_FLOOR,
    plot_coordination_errors,
    plot_inertial,
    plot_moving,
    plot_path_errors,
    plot_summary,
    save_figures,
)

STEMS = ("summary", *PANEL_NAMES)


# -- results ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def run2d():
    return simulate(paper2d_system(), 3.0, name="paper 2-D")


@pytest.fixture(scope="module")
def run2d_full():
    return simulate(paper2d_system(), 15.0, output_interval=0.01, name="paper 2-D")


@pytest.fixture(scope="module")
def run3d():
    return simulate(paper3d_system(), 2.0, output_interval=0.01, name="paper 3-D")


@pytest.fixture(scope="module")
def run_single():
    system = paper2d_system(positions=[[2.0, 1.0]], thetas=[0.0], formation=None, k_c=0.0)
    return simulate(system, 1.0, output_interval=0.05)


def _first(result, n):
    """The first ``n`` samples of a result (what a run that stopped early holds)."""
    per_time = ("t", "position", "position_moving", "theta", "target_state", "path_error",
                "coordination_error", "field_norm")
    return dataclasses.replace(result, **{k: getattr(result, k)[:n] for k in per_time})


def _lines_with_data(ax, points):
    """Lines of ``ax`` whose vertices equal ``points (n_t, n)``."""
    found = []
    for line in ax.get_lines():
        data = np.column_stack(line.get_data_3d() if points.shape[1] == 3 else line.get_data())
        if data.shape == points.shape and np.allclose(data, points, equal_nan=True):
            found.append(line)
    return found


def _formation_segments(ax, formation):
    """Two-point lines both of whose ends are agents of ``formation (N, n)``."""
    segments = []
    for line in ax.get_lines():
        raw = line.get_data_3d() if formation.shape[1] == 3 else line.get_data()
        data = np.column_stack(raw)
        if data.shape != (2, formation.shape[1]):
            continue
        ends = [int(np.argmin(np.linalg.norm(formation - p, axis=1))) for p in data]
        if np.allclose(formation[ends], data) and ends[0] != ends[1]:
            segments.append(tuple(sorted(e + 1 for e in ends)))
    return segments


def _ink(png):
    """Fraction of pixels of an image file that differ from its corner (background) colour."""
    img = mpimg.imread(png)[..., :3]
    return float(np.mean(np.any(np.abs(img - img[0, 0]) > 0.02, axis=-1))), img


# -- panel (c): path errors -----------------------------------------------------------------
def test_path_errors_one_log_line_per_agent_with_the_data(run2d):
    ax = plot_path_errors(run2d)
    lines = ax.get_lines()
    assert len(lines) == run2d.n_agents
    assert ax.get_yscale() == "log"
    for i, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_xdata(), run2d.t)
        np.testing.assert_array_equal(line.get_ydata(), run2d.path_error[:, i])
        assert line.get_label() == f"agent {i + 1}"
    assert ax.get_xlabel() == "time (s)"
    assert ax.get_ylabel() == "path error |P X - f(theta)| (m)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["agent 1", "agent 2"]
    assert ax.xaxis.get_gridlines()[0].get_visible()


def test_path_errors_zeros_are_clipped_to_the_floor(run2d):
    pe = run2d.path_error.copy()
    pe[: len(pe) // 2] = 0.0
    ax = plot_path_errors(dataclasses.replace(run2d, path_error=pe))
    y = ax.get_lines()[0].get_ydata()
    assert np.all(y > 0)
    np.testing.assert_array_equal(y, np.maximum(pe[:, 0], PATH_ERROR_FLOOR))
    assert ax.get_ylim()[0] > 0


def test_path_errors_decay_over_the_full_paper_run(run2d_full):
    ax = plot_path_errors(run2d_full)
    for line in ax.get_lines():
        y = line.get_ydata()
        assert y[0] > 0.5 and y[-1] < 1e-4  # the paper's Fig. 3(c): errors reach ~1e-5


# -- panel (d): coordination errors ---------------------------------------------------------
def test_coordination_errors_one_line_per_edge(run3d):
    ax = plot_coordination_errors(run3d)
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["edge 1-2", "edge 2-3", "edge 3-4"]
    for e, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_ydata(), run3d.coordination_error[:, e])
    assert ax.get_yscale() == "linear"
    assert ax.get_ylabel() == "coordination error (rad)"


def test_coordination_errors_without_edges_says_so(run_single):
    assert run_single.edges == ()
    ax = plot_coordination_errors(run_single)
    assert ax.get_lines() == []
    assert "no edges" in [t.get_text() for t in ax.texts]


# -- panel (a): inertial frame --------------------------------------------------------------
def test_inertial_draws_every_trajectory_and_the_moving_path(run2d):
    ax = plot_inertial(run2d, path_instants=3)
    for i in range(run2d.n_agents):
        (line,) = _lines_with_data(ax, run2d.position[:, i, :])
        assert line.get_label() == f"agent {i + 1}"
    (target,) = _lines_with_data(ax, run2d.target_position)
    assert target.get_linestyle() == "--" and target.get_color() == "k"
    # start and end of the target marked
    for k in (0, -1):
        marks = _lines_with_data(ax, run2d.target_position[[k]])
        assert marks and marks[0].get_marker() == "s"
    # start markers hollow, end markers filled, one of each per agent
    for i in range(run2d.n_agents):
        (start,) = _lines_with_data(ax, run2d.position[[0], i, :])
        (end,) = _lines_with_data(ax, run2d.position[[-1], i, :])
        assert start.get_marker() == end.get_marker() == "o"
        assert start.get_markerfacecolor() == "none" and end.get_markerfacecolor() != "none"
    # the path in {I} at t_0, t_mid, t_end: f(theta) moved by the target's pose at that time
    grey = [line for line in ax.get_lines() if line.get_color() == "0.55"]
    assert len(grey) == 3
    theta = np.linspace(0.0, run2d.path.period, len(grey[0].get_xdata()))
    for line, k in zip(grey, (0, len(run2d.t) // 2, -1), strict=True):
        expected = run2d.transform.inverse(run2d.path.evaluate(theta), run2d.target_state[k])
        np.testing.assert_allclose(np.column_stack(line.get_data()), expected, atol=1e-12)
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_aspect() == 1.0
    assert ax.get_title() == "(a) trajectories in {I}"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"target", "agent 1", "agent 2", "start", "end"} <= set(labels)


def test_inertial_without_path_or_transform_skips_the_path(run2d):
    for missing in ({"path": None}, {"transform": None}):
        ax = plot_inertial(dataclasses.replace(run2d, **missing))
        assert not [line for line in ax.get_lines() if line.get_color() == "0.55"]
        assert _lines_with_data(ax, run2d.position[:, 0, :])
    ax = plot_inertial(run2d, path_instants=0)
    assert not [line for line in ax.get_lines() if line.get_color() == "0.55"]
    with pytest.raises(ValueError, match="path_instants"):
        plot_inertial(run2d, path_instants=-1)


# -- panel (b): moving frame ----------------------------------------------------------------
def test_moving_draws_path_trajectories_and_the_formation(run2d):
    ax = plot_moving(run2d)
    k = int(np.argmin(np.abs(run2d.t - 0.75 * run2d.t[-1])))
    assert ax.get_title() == f"(b) robots in {{P}} (formation at t = {run2d.t[k]:.2f} s)"
    for i in range(run2d.n_agents):
        (line,) = _lines_with_data(ax, run2d.position_moving[:, i, :])
        assert line.get_label() == f"agent {i + 1}"
    # one period of the closed path, in {P}
    theta = np.linspace(0.0, run2d.path.period, 600)
    assert len(_lines_with_data(ax, run2d.path.evaluate(theta))) == 1
    # the formation: one segment per communication edge, between the agents' markers
    formation = run2d.position_moving[k]
    assert _formation_segments(ax, formation) == list(run2d.edges)
    for i in range(run2d.n_agents):
        assert _lines_with_data(ax, formation[[i]])[0].get_marker() == "o"
    assert sorted(t.get_text() for t in ax.texts) == ["1", "2"]
    assert ax.get_aspect() == 1.0


def test_moving_formation_at_the_papers_instant(run2d_full):
    ax = plot_moving(run2d_full, instant=11.34)
    assert ax.get_title() == "(b) robots in {P} (formation at t = 11.34 s)"
    k = int(np.argmin(np.abs(run2d_full.t - 11.34)))
    edges = [line for line in ax.get_lines() if line.get_gid() == "formation-edge"]
    assert len(edges) == len(run2d_full.edges)
    np.testing.assert_allclose(np.column_stack(edges[0].get_data()),
                               run2d_full.position_moving[k])
    # instants outside the run snap to its ends; non-finite instants are refused
    assert plot_moving(run2d_full, instant=99.0).get_title().endswith("t = 15.00 s)")
    with pytest.raises(ValueError, match="instant"):
        plot_moving(run2d_full, instant=float("nan"))


def test_moving_open_path_spans_the_covered_theta(run2d):
    line_path = Line([0.0, -1.0], [1.0, 0.0])
    ax = plot_moving(dataclasses.replace(run2d, path=line_path))
    theta = np.linspace(run2d.theta.min(), run2d.theta.max(), 600)
    assert _lines_with_data(ax, line_path.evaluate(theta))


def test_moving_3d_formation(run3d):
    ax = plot_moving(run3d)
    assert isinstance(ax, Axes3D)
    k = int(np.argmin(np.abs(run3d.t - 0.75 * run3d.t[-1])))
    assert sorted(_formation_segments(ax, run3d.position_moving[k])) == sorted(run3d.edges)
    assert ax.get_zlabel() == "z (m)"
    assert sorted(t.get_text().strip() for t in ax.texts) == ["1", "2", "3", "4"]


# -- axes handling --------------------------------------------------------------------------
def test_given_axes_are_drawn_on_and_returned(run2d, run3d):
    fig = Figure()
    ax = fig.add_subplot()
    assert plot_path_errors(run2d, ax) is ax
    assert plot_inertial(run2d, ax) is ax
    with pytest.raises(ValueError, match="3-D axes"):
        plot_inertial(run3d, fig.add_subplot())
    with pytest.raises(ValueError, match="2-D axes"):
        plot_moving(run2d, fig.add_subplot(projection="3d"))
    # time series of a 3-D run go on ordinary axes
    assert not isinstance(plot_path_errors(run3d), Axes3D)


@pytest.mark.slow
def test_no_figure_is_left_open(run2d, tmp_path):
    assert plt.get_fignums() == []
    plot_inertial(run2d)
    plot_moving(run2d)
    plot_path_errors(run2d)
    plot_coordination_errors(run2d)
    plot_summary(run2d)
    save_figures(run2d, tmp_path, formats=("png",), dpi=20)
    assert plt.get_fignums() == []


# -- the summary figure -----------------------------------------------------------------------
def test_summary_has_the_four_panels(run2d):
    fig = plot_summary(run2d, figsize=(10, 8))
    assert isinstance(fig, Figure)
    assert tuple(fig.get_size_inches()) == (10, 8)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "(a) trajectories in {I}"
    assert titles[1].startswith("(b) robots in {P}")
    assert titles[2:] == ["(c) path errors", "(d) coordination errors"]
    assert fig.axes[2].get_yscale() == "log"
    sup = fig.get_suptitle()
    assert "paper 2-D" in sup and "success" in sup and "FAILED" not in sup


@pytest.mark.slow
def test_summary_3d(run3d, tmp_path):
    fig = plot_summary(run3d)
    assert [isinstance(ax, Axes3D) for ax in fig.axes] == [True, True, False, False]
    assert fig.axes[0].get_zlabel() == "z (m)"
    for i in range(run3d.n_agents):
        assert _lines_with_data(fig.axes[0], run3d.position[:, i, :])
    paths = save_figures(run3d, tmp_path, formats=("png",), dpi=40)
    assert [p.name for p in paths] == [f"{s}.png" for s in STEMS]
    for p in paths:
        assert _ink(p)[0] > 0.02, p.name


@pytest.mark.slow
def test_failed_and_interrupted_runs_are_marked_and_still_drawn(run2d, tmp_path):
    failed = dataclasses.replace(_first(run2d, 200), status="failed",
                                 message="the field vanished at t = 0.4 s")
    fig = plot_summary(failed)
    assert "FAILED: the field vanished at t = 0.4 s" in fig.get_suptitle()
    assert len(fig.axes[2].get_lines()) == run2d.n_agents
    assert len(fig.axes[2].get_lines()[0].get_xdata()) == 200
    interrupted = dataclasses.replace(run2d, status="interrupted", message="Ctrl-C")
    assert "INTERRUPTED: Ctrl-C" in plot_summary(interrupted).get_suptitle()
    # partial data with non-finite samples (a blow-up) still plots without warnings
    pe = failed.path_error.copy()
    pe[-5:] = np.nan
    save_figures(dataclasses.replace(failed, path_error=pe), tmp_path, formats=("png",), dpi=20)


@pytest.mark.slow
def test_a_single_sample_and_a_single_agent(run2d, run_single, tmp_path):
    one = _first(run2d, 1)
    fig = plot_summary(one)
    assert fig.axes[1].get_title().endswith("(formation at t = 0.00 s)")
    assert _formation_segments(fig.axes[1], one.position_moving[0]) == [(1, 2)]
    assert fig.axes[2].get_lines()[0].get_marker() == "o"  # one point: shown as a dot
    save_figures(one, tmp_path / "one", formats=("png",), dpi=20)
    paths = save_figures(run_single, tmp_path / "single", formats=("png",), dpi=20)
    assert len(paths) == len(STEMS)
    assert "1 agent in 2-D" in plot_summary(run_single).get_suptitle()


# -- files ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_save_figures_writes_every_panel_in_every_format(run2d, tmp_path):
    out = tmp_path / "new" / "figures"
    dpi = 60
    paths = save_figures(run2d, out, formats=("png", "pdf", "svg"), dpi=dpi)
    assert paths == [out / f"{s}.{f}" for s in STEMS for f in ("png", "pdf", "svg")]
    assert sorted(os.listdir(out)) == sorted(p.name for p in paths)  # no temporary files left
    summary_px = np.round(plot_summary(run2d).get_size_inches() * dpi)
    for p in paths:
        head = p.read_bytes()[:8]
        if p.suffix == ".png":
            ink, img = _ink(p)
            size = np.array([img.shape[1], img.shape[0]])
            if p.stem == "summary":
                assert tuple(size) == tuple(summary_px), p.name
            else:  # a panel cut out of the summary: about a quarter of it
                assert np.all((0.3 * summary_px < size) & (size < 0.6 * summary_px)), p.name
            assert ink > (0.08 if p.stem == "summary" else 0.03), (p.name, ink)
            assert np.allclose(img[0, 0], 1.0)  # white background
        elif p.suffix == ".pdf":
            assert head.startswith(b"%PDF")
        else:
            assert b"<svg" in p.read_bytes()[:2000]
    # the agents' colours really are on the path-error panel (tab10 blue and orange)
    _, img = _ink(out / "path_errors.png")
    for rgb in ((0.122, 0.467, 0.706), (1.0, 0.498, 0.055)):
        assert np.sum(np.all(np.abs(img - rgb) < 0.03, axis=-1)) > 50
    umask = os.umask(0o022)
    os.umask(umask)
    assert (out / "summary.png").stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.slow
def test_save_figures_replaces_files_atomically(run2d, tmp_path, monkeypatch):
    save_figures(run2d, tmp_path, formats=("png",), dpi=20)
    before = (tmp_path / "summary.png").read_bytes()

    def broken_save(self, fname, *args, **kwargs):
        Path(fname).write_bytes(b"\x89PNG half a file")
        raise KeyboardInterrupt

    from PIL import Image

    monkeypatch.setattr(Image.Image, "save", broken_save)
    monkeypatch.setattr(Figure, "savefig", broken_save)
    with pytest.raises(KeyboardInterrupt):
        save_figures(run2d, tmp_path, formats=("png",), dpi=20)
    assert (tmp_path / "summary.png").read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == sorted(f"{s}.png" for s in STEMS)


def test_save_figures_rejects_bad_arguments(run2d, tmp_path):
    with pytest.raises(ValueError, match="formats"):
        save_figures(run2d, tmp_path, formats=("png", "doc"))
    with pytest.raises(ValueError, match="formats"):
        save_figures(run2d, tmp_path, formats=())
    with pytest.raises(ValueError, match="dpi"):
        save_figures(run2d, tmp_path, dpi=0)
    assert os.listdir(tmp_path) == []
    assert [p.name for p in save_figures(run2d, tmp_path, formats="PNG", dpi=10)] == [
        f"{s}.png" for s in STEMS
    ]


def test_summary_takes_a_figure_size(run2d):
    fig = plot_summary(run2d, figsize=(8, 6))
    assert len(fig.axes) == 4 and tuple(fig.get_size_inches()) == (8, 6)



def test_importing_selects_no_backend_and_no_pyplot():
    code = (
        "import sys\n"
        "import coopgvf.outputs.figures.panels\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "import matplotlib\n"
        "print(getattr(matplotlib.rcParams, '_get_backend_or_none', lambda: None)())\n"
    )
    env = {**os.environ, "MPLBACKEND": "", "DISPLAY": "", "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "None"  # no backend was selected on import


def test_theta_unit_follows_the_path(tmp_path):
    """theta is arc length (m) on a spline, an angle (rad) on the closed forms: the labels,
    the table and the files say so."""
    from coopgvf import Formation, GuidingField
    from coopgvf.model.paths import SplinePath
    from coopgvf.outputs.run_data import write_results

    path = SplinePath([[2, 0], [0, 1], [-2, 0], [0, -1]], closed=True)
    system = paper2d_system(field=GuidingField(path), formation=Formation.chain(2, 0.5))
    res = simulate(system, 1.0, method="rk4", step=0.01, output_interval=0.1)
    assert res.theta_unit == "m" and simulate(paper2d_system(), 0.1).theta_unit == "rad"
    ax = plot_coordination_errors(res)
    assert ax.get_ylabel() == "coordination error (m)"
    plt.close(ax.figure)
    write_results(res, tmp_path)
    import xarray as xr

    with xr.open_dataset(tmp_path / "results.nc") as ds:
        assert ds["theta"].attrs["units"] == "m"
        assert ds["coordination_error"].attrs["units"] == "m"
