"""The command line and the output files, end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from conftest import singular_scenario
from coopgvf.cli import main
from coopgvf.scenario import builtin_names, builtin_text, load_text

FAILING = singular_scenario(step=0.001, output_interval=0.01)


def run(*args: str) -> int:
    return main(list(args))


def test_scenarios_lists_the_builtins(capsys):
    assert run("scenarios") == 0
    out = capsys.readouterr().out
    for name in ("paper-2d", "paper-3d", "ring-2d"):
        assert name in out
    assert len(out.strip().splitlines()) == len(builtin_names())


def test_show_prints_loadable_toml(capsys):
    assert run("show", "paper-3d") == 0
    text = capsys.readouterr().out
    assert text == builtin_text("paper-3d")
    assert load_text(text).name == "paper-3d"


def test_validate(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text(builtin_text("paper-2d"))
    assert run("validate", str(good)) == 0
    assert "valid scenario 'paper-2d'" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text(builtin_text("paper-2d").replace("turn_rate", "turn_rat"))
    assert run("validate", str(bad)) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopgvf: error:") and "turn_rat" in err
    assert len(err.strip().splitlines()) == 1


def test_run_writes_the_documented_files(tmp_path, capsys):
    out = tmp_path / "p2"
    assert run("run", "paper-2d", "--out", str(out), "--no-figures", "--quiet") == 0
    ds = xr.open_dataset(out / "results.nc")
    try:
        assert set(ds.coords) >= {"time", "agent", "axis", "edge"}
        assert list(ds["agent"].values) == [1, 2]
        assert list(ds["axis"].values) == ["x", "y"]
        assert list(ds["edge"].values) == ["1-2"]
        for name, dims in {
            "position": ("time", "agent", "axis"),
            "position_moving": ("time", "agent", "axis"),
            "theta": ("time", "agent"),
            "path_error": ("time", "agent"),
            "coordination_error": ("time", "edge"),
            "field_norm": ("time", "agent"),
            "target_position": ("time", "axis"),
        }.items():
            assert ds[name].dims == dims, name
        assert ds["target_attitude"].dims[0] == "time"
        assert ds.attrs["solver_status"] == "success"
        assert "coopgvf_version" in ds.attrs
        assert load_text(ds.attrs["scenario"]).name == "paper-2d"
        assert float(ds["time"][-1]) == 15.0
        assert float(ds["path_error"].isel(time=-1).max()) < 1e-5
    finally:
        ds.close()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "success"
    assert summary["max_final_path_error"] < 1e-5
    assert 5 < summary["path_error_below_1e-3_after"] < 9
    assert summary["rhs_evaluations"] > 0 and summary["min_field_norm"] > 0
    assert set(summary["final_coordination_error"]) == {"1-2"}
    assert load_text((out / "scenario.toml").read_text()).name == "paper-2d"
    assert not (out / "figures").exists()


@pytest.mark.slow
def test_run_with_figures_and_plot_redraws_them(tmp_path, capsys):
    out = tmp_path / "p3"
    assert run("run", "paper-3d", "--out", str(out), "--set", "t_end=2", "--quiet") == 0
    figs = sorted(p.name for p in (out / "figures").iterdir())
    assert "summary.png" in figs and "path_errors.pdf" not in figs
    (out / "figures" / "summary.png").unlink()
    assert run("plot", str(out)) == 0
    assert (out / "figures" / "summary.png").stat().st_size > 10_000


def test_existing_results_are_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "again"
    args = ("run", "paper-2d", "--out", str(out), "--no-figures", "--quiet", "--set", "t_end=1")
    assert run(*args) == 0
    before = (out / "results.nc").read_bytes()
    assert run(*args[:-1], "t_end=2") == 2
    err = capsys.readouterr().err
    assert "already holds results" in err and "--force" in err
    assert (out / "results.nc").read_bytes() == before
    assert run(*args[:-1], "t_end=2", "--force") == 0
    with xr.open_dataset(out / "results.nc") as ds:
        assert float(ds["time"][-1]) == 2.0


@pytest.mark.slow
def test_forced_run_removes_the_earlier_runs_figures_and_message_log(tmp_path):
    """Replaced results must not sit beside pictures or logs of the run they replace."""
    out = tmp_path / "again"
    base = ("run", "paper-2d", "--out", str(out), "--quiet", "--set", "t_end=1")
    assert run(*base, "--set", "communication.rate=5", "--set", "solver.method=rk4",
               "--set", "solver.step=0.01") == 0
    assert (out / "figures" / "summary.png").exists() and (out / "communication.nc").exists()
    notes = out / "figures" / "notes.txt"
    notes.write_text("mine")  # not a figure: kept
    assert run(*base, "--no-figures", "--force") == 0
    assert not (out / "communication.nc").exists()
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["notes.txt"]
    notes.unlink()
    assert run(*base, "--no-figures", "--force") == 0
    # the figures went with the run that held notes.txt; the folder, emptied by the user, stays
    assert list((out / "figures").iterdir()) == []


def test_set_overrides(tmp_path):
    out = tmp_path / "ring"
    assert run("run", "ring-2d", "--out", str(out), "--no-figures", "--quiet",
               "--set", "ring.agents=7", "--set", "t_end=1", "--set", "solver.step=0.02",
               "--set", "solver.output_interval=0.1") == 0
    with xr.open_dataset(out / "results.nc") as ds:
        assert ds.sizes["agent"] == 7 and ds.sizes["edge"] == 7
        np.testing.assert_allclose(ds["time"].values, np.linspace(0, 1, 11), atol=1e-12)


@pytest.mark.slow
def test_failed_run_keeps_partial_results(tmp_path, capsys):
    src = tmp_path / "singular.toml"
    src.write_text(FAILING)
    out = tmp_path / "failed"
    assert run("run", str(src), "--out", str(out), "--no-figures", "--quiet") == 1
    err = capsys.readouterr().err
    assert "run failed" in err and "singular" in err and "partial results" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    with xr.open_dataset(out / "results.nc") as ds:
        assert ds.attrs["solver_status"] == "failed"
        assert 0.9 < float(ds["time"][-1]) < 1.0


def test_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert run("run", "paper-2d", "--out", str(blocker), "--no-figures", "--quiet") == 2
    assert "not a directory" in capsys.readouterr().err
    assert blocker.read_text() == "x"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["run", "no-such-scenario"], "no-such-scenario"),
        (["run", "paper-2d", "--set", "t_end=-1"], "t_end"),
        (["run", "paper-2d", "--set", "field.k=[1, 2, 3]"], "field.k"),
        (["run", "paper-2d", "--set", "target.turn_rate=__import__('os').system('x')"],
         "attribute"),
        (["show", "nope"], "nope"),
        (["plot", "/nonexistent/dir"], "results.nc"),
    ],
)
@pytest.mark.slow
def test_errors_are_one_line_without_traceback(args, needle, tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "coopgvf.cli", *args, "--out", str(tmp_path / "o")]
        if args[0] == "run" else [sys.executable, "-m", "coopgvf.cli", *args],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("coopgvf: error:") and needle in lines[0]
    assert "Traceback" not in proc.stderr
    assert not Path(tmp_path / "o" / "results.nc").exists()


def test_debug_shows_the_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "coopgvf.cli", "--debug", "show", "nope"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode != 0 and "Traceback" in proc.stderr
