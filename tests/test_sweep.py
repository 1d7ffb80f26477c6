"""Parameter sweeps: the sweep file, one run's record, and whole sweeps on Dask clusters.

The cluster tests run real Dask schedulers and worker processes on this machine: the
default local cluster that ``coopgvf sweep`` starts itself, and a separate cluster on
loopback (started here) that the sweep reaches through ``--scheduler ADDRESS`` only.
"""

from __future__ import annotations

import csv
import json
import os
import time

import numpy as np
import pytest
import xarray as xr

from coopgvf.cli import main
from coopgvf.studies.sweep import (
    SweepError,
    builtin_sweep_names,
    load_sweep,
    load_sweep_text,
    read_records,
    run_point,
    run_sweep,
)

distributed = pytest.importorskip("distributed")

TINY = """\
name = "tiny"
base = "paper-2d"
overrides = ["t_end=3"]
[[parameters]]
key = "field.g"
values = [0.5, 2.0]
[[parameters]]
key = "field.k_c"
values = [1.0, 5.0]
[collect]
times = [1, 3, 5]
thresholds = [0.1, 1e-3]
summary = ["max_final_path_error", "rhs_evaluations", "wall_time_s"]
"""

# one good run, one invalid scenario (k_c < 0), one that fails at run time (sqrt(1 - t) is
# NaN after t = 1 s): the sweep must record all three and finish
FAILING = """\
name = "failing"
base = "paper-2d"
mode = "zip"
overrides = ["t_end=3"]
[[parameters]]
key = "field.k_c"
values = [1.0, -1.0, 1.0]
[[parameters]]
key = "target.turn_rate"
values = ["0.5*sin(t)", "0.5*sin(t)", "sqrt(1 - t)"]
[collect]
times = [0.5, 2]
"""


@pytest.fixture(scope="module")
def loopback():
    """A separate Dask cluster (scheduler and two worker processes) on 127.0.0.1; the tests
    give the sweep only its address."""
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address=None,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
    )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def write(tmp_path, text: str, name: str = "sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def without_timings(ds: xr.Dataset) -> xr.Dataset:
    return ds.drop_vars(["wall_time", "wall_time_s"], errors="ignore")


# ----------------------------------------------------------------------------- the file


def test_builtin_gain_g():
    assert "gain-g" in builtin_sweep_names()
    sweep = load_sweep("gain-g")
    assert sweep.dims == ("field.g", "field.k_c")
    g, k_c = sweep.values
    assert len(g) == 14 and g[0] == pytest.approx(0.05) and g[-1] == pytest.approx(100.0)
    np.testing.assert_allclose(np.diff(np.log(g)), np.log(2000) / 13)
    assert k_c == [0.5, 1.0, 5.0]
    assert sweep.shape == (14, 3) and sweep.n_runs == 42
    assert "t_end=30" in sweep.spec.overrides
    assert sweep.spec.collect.times == [2, 5, 10, 15, 30]
    assert sweep.spec.collect.thresholds == [1e-3]


def test_grid_zip_range_and_random_expand():
    grid = load_sweep_text(TINY)
    points = grid.points()
    assert [p.values for p in points] == [(0.5, 1.0), (0.5, 5.0), (2.0, 1.0), (2.0, 5.0)]
    assert points[2].overrides == ("t_end=3", "field.g=2.0", "field.k_c=1.0")
    assert [p.index for p in points] == [0, 1, 2, 3]

    text = """
name = "r"
base = "paper-2d"
mode = "zip"
[[parameters]]
key = "field.g"
range = {start = 0.1, stop = 0.5, num = 5}
[[parameters]]
key = "field.k_c"
random = {low = 0.01, high = 10, num = 5, seed = 7, distribution = "loguniform"}
[[parameters]]
key = "agents.1.theta"
random = {low = -1, high = 1, num = 5, seed = 7}
"""
    zipped = load_sweep_text(text)
    g, k_c, theta = zipped.values
    np.testing.assert_allclose(g, [0.1, 0.2, 0.3, 0.4, 0.5])
    assert all(0.01 <= v < 10 for v in k_c) and all(-1 <= v < 1 for v in theta)
    assert load_sweep_text(text).values == zipped.values  # seeded: the same draws again
    assert zipped.shape == (5,)
    assert zipped.points()[3].values == (g[3], k_c[3], theta[3])
    # overrides read the values back exactly
    assert float(zipped.points()[3].overrides[1].split("=")[1]) == k_c[3]
    # formulas become quoted TOML strings
    fail = load_sweep_text(FAILING)
    assert fail.points()[2].overrides[-1] == 'target.turn_rate="sqrt(1 - t)"'
    assert fail.digest != grid.digest and load_sweep_text(TINY).digest == grid.digest


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('key = "field.g"', 'key = "field.g"\nvalus = [1]'), "unknown key 'valus' in parameters.0"
         " (did you mean 'values'?)"),
        (("values = [0.5, 2.0]", "values = [0.5]\nrange = {start = 1, stop = 2, num = 2}"),
         "exactly one of values, range, random (got values and range)"),
        (("values = [0.5, 2.0]", ""), "exactly one of values, range, random (got none)"),
        (("values = [0.5, 2.0]", 'range = {start = 0, stop = 2, num = 3, spacing = "log"}'),
         "spacing 'log' needs start > 0"),
        (("values = [0.5, 2.0]", "random = {low = 1, high = 1, num = 3, seed = 0}"),
         "low must be < high"),
        (("values = [0.5, 2.0]", "random = {low = 0, high = 1, num = 3}"),
         "missing required key 'seed' in parameters.0.random"),
        (("values = [0.5, 2.0]", "values = [0.5, 0.5]"), "'field.g' repeats a value"),
        (('key = "field.k_c"', 'key = "field.g"'), "'field.g' is swept more than once"),
        (('overrides = ["t_end=3"]', 'overrides = ["t_end=3", "field.g=1"]'),
         "'field.g' is also a swept parameter"),
        (('values = [1.0, 5.0]', 'values = [1.0, 5.0, 7.0]\n[[parameters]]\nkey = "t_end"\n'
          'values = [1, 2]'), "'t_end' is also a swept parameter"),
        (('"rhs_evaluations"', '"rhs_evals"'), "collect.summary.1"),
        (('base = "paper-2d"', 'base = "paper-9d"'), "no built-in scenario of that name"),
        (('overrides = ["t_end=3"]', 'overrides = ["t_end"]'), "expected KEY=VALUE"),
        (('overrides = ["t_end=3"]', 'overrides = ["agents.7.theta=1"]'), "has 2 entries"),
        (('key = "field.g"', 'key = "field..g"'), "must be a dotted path"),
        (('key = "field.g"', 'key = "time"'), "a name the dataset uses itself"),
        (("times = [1, 3, 5]", "times = [1, 1]"), "times: entries must be distinct"),
        (("thresholds = [0.1, 1e-3]", "thresholds = [0]"), "thresholds must be finite and > 0"),
        (("name = \"tiny\"", "name = 3"), "name: must be a valid string, got 3"),
        (("values = [0.5, 2.0]", "values = [[1, 2]]"),
         "parameters.0.values.0: must be a number, a string or a boolean, got [1, 2]"),
        (("values = [0.5, 2.0]", 'range = {start = "pi", stop = 2, num = 3}'),
         "parameters.0.range.start: must be a number, got 'pi'"),
    ],
)
def test_refusals_name_the_key(change, message):
    old, new = change
    assert old in TINY
    with pytest.raises(SweepError) as info:
        load_sweep_text(TINY.replace(old, new), source="s.toml")
    assert str(info.value).startswith("s.toml: ")
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_zip_needs_as_many_values_each():
    text = TINY.replace('base = "paper-2d"', 'base = "paper-2d"\nmode = "zip"')
    assert load_sweep_text(text).shape == (2,)
    with pytest.raises(SweepError, match=r"pairs the i-th .* field.g: 2, field.k_c: 3"):
        load_sweep_text(text.replace("[1.0, 5.0]", "[1.0, 5.0, 7.0]"))


def test_base_file_is_relative_to_the_sweep_file(tmp_path):
    from coopgvf.scenario import builtin_text

    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "mine.toml").write_text(builtin_text("paper-2d").replace("a = 2.0",
                                                                                 "a = 3.0"))
    (tmp_path / "sweeps").mkdir()
    path = write(tmp_path / "sweeps", TINY.replace('"paper-2d"', '"../scen/mine.toml"'))
    sweep = load_sweep(path)
    assert "a = 3.0" in sweep.base_text
    # editing the base scenario changes the definition a resumed sweep is checked against
    assert sweep.digest != load_sweep_text(TINY).digest
    with pytest.raises(SweepError, match="no sweep file 'nope' and no built-in sweep"):
        load_sweep("nope")


# ----------------------------------------------------------------------------- one run


def test_run_point_records_success_invalid_and_runtime_failure():
    collect = {"times": [0.5, 2.0, 4.0], "thresholds": [0.5, 1e-9],
               "summary": ["max_final_path_error", "rhs_evaluations"]}
    ok = run_point("paper-2d", None, ["t_end=3", "field.g=2"], collect)
    assert ok["status"] == "success" and ok["message"] == "the run reached t_end"
    assert ok["t_final"] == pytest.approx(3.0)
    assert ok["coordination_error"][0] > 0 and ok["coordination_error"][2] is None
    assert ok["path_error"][2] is None
    settle, never = ok["coordination_settle_time"]
    assert 0 <= settle <= 3 and never is None  # 1e-9 is not reached in 3 s
    assert ok["summary"]["rhs_evaluations"] > 0
    assert any("above the paper's sufficient bound" in w for w in ok["warnings"])
    json.dumps(ok, allow_nan=False)  # plain JSON, no NaN

    bad = run_point("paper-2d", None, ["t_end=3", "field.k_c=-1"], collect)
    assert bad["status"] == "failed"
    assert bad["message"].startswith("invalid scenario: paper-2d: field.k_c: must be >= 0")
    assert bad["coordination_error"] == [None, None, None]

    crash = run_point("paper-2d", None, ['target.turn_rate="sqrt(1 - t)"', "t_end=3"], collect)
    assert crash["status"] == "failed"
    assert crash["message"].startswith("run failed: the right-hand side became non-finite")
    assert crash["t_final"] == pytest.approx(1.0, abs=0.02)
    # values before the failure are kept, later ones and the settling times are not
    assert crash["coordination_error"][0] is not None
    assert crash["coordination_error"][1:] == [None, None]
    assert crash["coordination_settle_time"] == [None, None]


# ----------------------------------------------------------------------------- clusters


@pytest.mark.dask
def test_local_cluster_and_scheduler_address_give_the_same_dataset(tmp_path, loopback, capsys):
    sweep_file = write(tmp_path, TINY)
    local, remote = tmp_path / "local", tmp_path / "remote"
    assert main(["sweep", str(sweep_file), "--workers", "2", "--out", str(local)]) == 0
    assert main(["sweep", str(sweep_file), "--scheduler", loopback, "--out", str(remote)]) == 0
    out = capsys.readouterr().out
    assert "tiny: 4 runs" in out and "0 failed" in out

    with xr.open_dataset(local / "sweep.nc") as a, xr.open_dataset(remote / "sweep.nc") as b:
        a, b = a.load(), b.load()
    xr.testing.assert_identical(without_timings(a), without_timings(b))
    assert a["coordination_error"].dims == ("field.g", "field.k_c", "time")
    assert a["coordination_settle_time"].dims == ("field.g", "field.k_c", "threshold")
    assert list(a["field.g"].values) == [0.5, 2.0]
    assert (a["status"].values == "success").all()
    assert np.isnan(a["coordination_error"].sel(time=5)).all()  # after t_end = 3
    assert np.isfinite(a["coordination_error"].sel(time=3)).all()
    # the same numbers as a run of the scenario on its own
    from coopgvf.scenario import load_scenario
    from coopgvf.scenario.runner import run

    with pytest.warns(UserWarning, match="above the paper's sufficient bound"):
        scenario = load_scenario("paper-2d", ["t_end=3", "field.g=2.0", "field.k_c=5.0"])
    single = run(scenario)
    assert a["coordination_error"].sel({"field.g": 2.0, "field.k_c": 5.0, "time": 3}) == (
        pytest.approx(abs(single.coordination_error[-1, 0]), rel=1e-12))
    assert a["max_final_path_error"].sel({"field.g": 2.0, "field.k_c": 5.0}) == (
        pytest.approx(single.path_error[-1].max(), rel=1e-12))

    rows = list(csv.DictReader((local / "sweep.csv").read_text().splitlines()))
    assert len(rows) == 4 and rows[3]["field.g"] == "2.0" and rows[3]["field.k_c"] == "5.0"
    assert float(rows[3]["coordination_error@t=3"]) == pytest.approx(
        float(a["coordination_error"].sel({"field.g": 2.0, "field.k_c": 5.0, "time": 3})))
    assert rows[0]["coordination_error@t=5"] == ""
    assert (local / "sweep.png").stat().st_size > 10_000
    assert sorted(p.name for p in (local / "runs").iterdir()) == [f"{i}.json" for i in range(4)]


@pytest.mark.dask
def test_a_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path, loopback, capsys):
    path = write(tmp_path, FAILING)
    code = main(["sweep", str(path), "--scheduler", loopback, "--out", str(tmp_path / "o")])
    assert code == 1
    err = capsys.readouterr().err
    assert "2 of 3 runs failed" in err and "run 1 failed: invalid scenario" in err
    with xr.open_dataset(tmp_path / "o" / "sweep.nc") as ds:
        ds = ds.load()
    assert ds["status"].dims == ("run",)
    assert list(ds["status"].values) == ["success", "failed", "failed"]
    assert list(ds["target.turn_rate"].values) == ["0.5*sin(t)", "0.5*sin(t)", "sqrt(1 - t)"]
    assert "field.k_c: must be >= 0" in str(ds["message"].values[1])
    assert "non-finite at t = 1" in str(ds["message"].values[2])
    assert np.isfinite(ds["coordination_error"].values[0]).all()
    assert np.isnan(ds["coordination_error"].values[1]).all()
    assert np.isfinite(ds["coordination_error"].sel(time=0.5).values[2])
    assert ds.attrs["runs_failed"] == 2 and ds.attrs["runs_finished"] == 3
    assert not (tmp_path / "o" / "sweep.png").exists()  # zip mode: no figure


@pytest.mark.dask
def test_interrupted_sweep_resumes_without_redoing_finished_runs(tmp_path, loopback):
    sweep = load_sweep(write(tmp_path, TINY))
    out = tmp_path / "o"
    seen = []

    def stop_after_first(index, record):
        seen.append(index)
        raise KeyboardInterrupt

    first = run_sweep(sweep, out, scheduler=loopback, on_record=stop_after_first, progress=True)
    assert first.interrupted and first.n_computed == 1 and first.n_pending == 3
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert sorted(ds["status"].values.ravel()) == ["pending"] * 3 + ["success"]
    done = read_records(out)
    assert list(done) == seen
    before = {i: (out / "runs" / f"{i}.json").read_bytes() for i in done}

    second = run_sweep(sweep, out, scheduler=loopback)
    assert not second.interrupted and second.complete
    assert second.n_skipped == 1 and second.n_computed == 3
    for i, text in before.items():  # untouched: not run again
        assert (out / "runs" / f"{i}.json").read_bytes() == text
    assert sorted(read_records(out)) == [0, 1, 2, 3]

    third = run_sweep(sweep, out, scheduler=loopback)  # nothing left to do: no cluster needed
    assert third.n_skipped == 4 and third.n_computed == 0

    changed = load_sweep_text(TINY.replace("[0.5, 2.0]", "[0.5, 3.0]"))
    with pytest.raises(SweepError, match="holds a sweep with a different definition"):
        run_sweep(changed, out, scheduler=loopback)
    forced = run_sweep(changed, out, scheduler=loopback, force=True, figures=False)
    assert forced.n_skipped == 0 and forced.n_computed == 4 and forced.complete
    assert not (out / "sweep.png").exists()
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert list(ds["field.g"].values) == [0.5, 3.0]


def test_cli_refusals_are_one_line(tmp_path, capsys):
    assert main(["sweep", "no-such-sweep"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopgvf: error: no sweep file 'no-such-sweep'") and err.count("\n") == 1
    path = write(tmp_path, TINY)
    code = main(["sweep", str(path), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path / "o")])
    assert code == 2
    assert "cannot be used with --scheduler" in capsys.readouterr().err
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "results.nc").write_text("")
    assert main(["sweep", str(path), "--out", str(tmp_path / "run")]) == 2
    assert "already holds results" in capsys.readouterr().err


def test_local_workers_share_the_cores_for_the_kernel(monkeypatch):
    from coopgvf.studies.sweep.cluster import _kernel_threads_per_worker

    monkeypatch.delenv("COOPGVF_THREADS", raising=False)
    cores = len(os.sched_getaffinity(0))
    assert _kernel_threads_per_worker(1) == str(cores)
    assert _kernel_threads_per_worker(cores) == "1"
    assert _kernel_threads_per_worker(4 * cores) == "1"
    monkeypatch.setenv("COOPGVF_THREADS", "3")
    assert _kernel_threads_per_worker(2) == "3"


def test_time_limit_stops_a_crawling_run_and_records_it():
    """turn_rate = 1/(1-t) makes DOP853 crawl towards t = 1 (about 20 s without a limit)."""
    slow = ["t_end=2", 'target.turn_rate="1/(1-t)"']
    start = time.perf_counter()
    rec = run_point("paper-2d", None, slow, time_limit=0.5)
    assert time.perf_counter() - start < 10
    assert rec["status"] == "failed"
    assert rec["message"].startswith("run failed: over the time limit of 0.5 s (wall clock), at t")
    fine = run_point("paper-2d", None, ["t_end=1"], time_limit=60)
    assert fine["status"] == "success"


def test_time_limit_in_the_sweep_file():
    sweep = load_sweep_text("time_limit = 30\n" + TINY)
    assert sweep.spec.time_limit == 30 and sweep.definition()["time_limit"] == 30.0
    plain = load_sweep_text(TINY)
    assert "time_limit" not in plain.definition()  # earlier sweeps keep their digest
    assert plain.digest != sweep.digest
    for bad in ("0", "-1", '"fast"', "inf"):
        with pytest.raises(SweepError, match="time_limit"):
            load_sweep_text(f"time_limit = {bad}\n" + TINY)
