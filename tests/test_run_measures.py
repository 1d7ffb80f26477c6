"""Each run's own units and measures: theta's unit from the scenario, errors at the path's scale."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coopgvf.cli import main
from coopgvf.engine.flight_measures import flight_metrics
from coopgvf.engine.summary import closed_path_measures, path_size
from coopgvf.errors import ScenarioError
from coopgvf.scenario import load_scenario
from coopgvf.scenario.runner import run


@pytest.fixture(scope="module")
def paper2d():
    return run(load_scenario("paper-2d", ["t_end=6"]))


def test_closed_path_measures_at_the_path_scale(paper2d):
    r = paper2d
    assert path_size(r) == pytest.approx(4.0, rel=1e-6)  # the 2 x 1 ellipse: 4 m across
    m = closed_path_measures(r, window=2.0)
    last = r.t >= r.t[-1] - 2.0
    assert m["path_error_max_pct"] == pytest.approx(100 * r.path_error[last].max() / 4.0, rel=1e-5)
    lap = 2 * np.pi
    assert m["coordination_max_pct_lap"] == pytest.approx(
        100 * np.abs(r.coordination_error[last]).max() / lap, rel=1e-5)
    # reach_s: every path error below 2 % of the size from then on, not just before
    k = int(np.searchsorted(r.t, m["reach_s"]))
    assert np.all(r.path_error[k:].max(axis=1) < 0.02 * 4.0)
    assert r.path_error[k - 1].max() >= 0.02 * 4.0
    assert m["roll_rms_rad"] is None  # unicycles do not bank


def test_summary_holds_the_same_measures_as_flight_metrics(paper2d):
    s = paper2d.summary()
    assert s["theta_unit"] == "rad"
    closed = s["closed_path"]
    window = closed.pop("window_s")
    assert window == pytest.approx(0.25 * 6.0)
    assert closed == flight_metrics(paper2d, window=window)  # one implementation


def test_open_path_has_no_closed_path_measures():
    import re

    text = re.sub(r"\[path\].*?(?=\n\[target\])",
                  '[path]\nkind = "line"\npoint = [0.0, 0.0]\ndirection = [1.0, 0.0]\n',
                  load_scenario("paper-2d").source_text, flags=re.DOTALL)
    from coopgvf.scenario.loader import load_text

    r = run(load_text(text, ["t_end=1"]))
    assert "closed_path" not in r.summary()


def test_theta_unit_from_the_scenario():
    sc = load_scenario("paper-3d-fixed-wing")
    assert sc.build_system().field.path.theta_unit == "s"
    text = load_scenario("paper-2d").source_text.replace('kind = "ellipse"',
                                                         'kind = "ellipse"\ntheta_unit = "m"')
    from coopgvf.scenario.loader import load_text

    assert load_text(text).build_system().field.path.theta_unit == "m"
    bad = text.replace('theta_unit = "m"', 'theta_unit = "m; rm -rf"')
    with pytest.raises(ScenarioError, match="theta_unit"):
        load_text(bad)


@pytest.mark.slow
def test_cli_table_of_an_aircraft_run_speaks_its_units(tmp_path, capsys):
    out = tmp_path / "fw"
    assert main(["run", "paper-3d-fixed-wing", "--set", "t_end=20", "--out", str(out),
                 "--no-figures"]) == 0
    table = capsys.readouterr().out
    assert "coordination error, edge 1-2 (s)" in table
    assert "% of a lap" in table and "% of the path's" in table and "RMS roll" in table
    assert "1e-3" not in table
    summary = json.loads((out / "summary.json").read_text())
    assert summary["theta_unit"] == "s" and summary["closed_path"]["roll_rms_rad"] > 0
