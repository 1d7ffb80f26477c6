"""The view of a run with [avoidance]: the least distance against the separation, the obstacles."""

from __future__ import annotations

import dataclasses
import functools
from types import SimpleNamespace

import numpy as np
import pytest

from coopgvf.engine.result import SimulationResult
from coopgvf.outputs.animation import AnimationError
from coopgvf.outputs.view import view_data
from coopgvf.outputs.view_avoidance import OUTLINE_SAMPLES, obstacle_loops
from coopgvf.scenario import load_scenario
from coopgvf.scenario.runner import run

OBSTACLES = ('avoidance.obstacles=[{center = [1.5, 0.0], radius = 0.2, frame = "inertial"}, '
             '{center = [-1.0, 0.5], radius = 0.1, frame = "moving"}]')


SHORT = ("t_end=1.0", "solver.output_interval=0.05")


@functools.cache
def result(name, *overrides):
    res = run(load_scenario(name, list(overrides)))
    # through results.nc's layout and back, as `coopgvf view` reads it
    back = SimulationResult.from_xarray(res.to_xarray(), path=res.path, transform=res.transform)
    return res, back


def traces(fig, name):
    return [tr for tr in fig["data"] if tr.get("name", "").startswith(name)]


def xy(trace):
    pts = np.array([trace["x"], trace["y"]], dtype=float).T
    return pts[np.all(np.isfinite(pts), axis=1)]


def test_crossing_2d_view_has_the_least_distance_and_the_obstacles():
    res, back = result("crossing-2d", *SHORT, OBSTACLES)
    assert back.attrs["obstacles"] == res.attrs["obstacles"]
    fig = view_data(back)["figure"]
    (dist,) = traces(fig, "least distance between agents")
    (sep,) = traces(fig, "separation (0.5 m)")
    assert dist["xaxis"] == sep["xaxis"] == "x6"
    assert sep["y"] == [0.5, 0.5]
    d = np.asarray(res.extra["min_distance"][1])
    np.testing.assert_allclose(dist["y"], d, rtol=1e-3)  # every sample (a short run)
    assert min(dist["y"]) >= 0.5  # the filter keeps the separation
    assert traces(fig, "least clearance from an obstacle")
    assert fig["layout"]["xaxis6"]["anchor"] == "y6"
    assert len(fig["frames"][0]["layout"]["shapes"]) == 4  # a cursor in each plot over time
    (fixed,) = traces(fig, "obstacle 1 (in {I})")
    assert fixed["xaxis"] == "x" and fixed["fill"] == "toself"
    np.testing.assert_allclose(np.linalg.norm(xy(fixed) - [1.5, 0.0], axis=1), 0.2, atol=1e-3)
    carried = traces(fig, "obstacle 2 (fixed in {P})")
    assert sorted(tr["xaxis"] for tr in carried) == ["x", "x2"]  # in {P}, and carried in {I}
    (carried,) = [tr for tr in carried if tr["xaxis"] == "x2"]
    np.testing.assert_allclose(np.linalg.norm(xy(carried) - [-1.0, 0.5], axis=1), 0.1,
                               atol=1e-3)


def test_a_moving_obstacle_moves_with_the_target_in_the_inertial_scene():
    res, back = result("obstacle-2d", "t_end=1.0")
    fig = view_data(back)["figure"]
    static = traces(fig, "obstacle 1 (fixed in {P})")
    in_p = [tr for tr in static if tr["xaxis"] == "x2"]
    in_i = [k for k, tr in enumerate(fig["data"]) if tr in static and tr["xaxis"] == "x"]
    assert len(in_p) == 1 and len(in_i) == 1
    np.testing.assert_allclose(np.linalg.norm(xy(in_p[0]) - [0.0, 1.0], axis=1), 0.2, atol=1e-3)
    k = in_i[0]
    centres = []
    for frame in fig["frames"]:
        sample = int(frame["name"])
        data = frame["data"][frame["traces"].index(k)]
        zeta, t = res.target_state[sample], float(res.t[sample])
        centre = res.transform.inverse(np.array([[0.0, 1.0]]), zeta, t)[0]
        np.testing.assert_allclose(np.linalg.norm(xy(data) - centre, axis=1), 0.2, atol=1e-3)
        centres.append(centre)
    assert np.ptp(np.array(centres), axis=0).max() > 0.3  # it moved with the target
    assert "least clearance from an obstacle" in [tr["name"] for tr in fig["data"]]


def test_a_run_without_avoidance_has_no_such_plot_and_bad_obstacles_are_refused():
    res, _ = result("crossing-2d", *SHORT, OBSTACLES)
    plain = dataclasses.replace(res, extra={k: v for k, v in res.extra.items()
                                            if k != "min_distance"})
    fig = view_data(plain)["figure"]
    assert "xaxis6" not in fig["layout"] and not traces(fig, "obstacle")
    assert len(obstacle_loops(res)) == 2 and obstacle_loops(res)[0].loops[0].shape == (
        OUTLINE_SAMPLES, 2)
    for bad, words in [({"center": [0.0], "radius": 1.0, "frame": "inertial"}, "obstacle 1 needs"),
                       ({"center": [0.0, 0.0], "radius": -1.0, "frame": "inertial"}, "radius > 0"),
                       ({"center": [0.0, 0.0], "radius": 1.0, "frame": "up"}, "frame must be"),
                       ({"radius": 1.0}, "must have a center")]:
        broken = dataclasses.replace(res, attrs={**res.attrs, "obstacles": [bad]})
        with pytest.raises(AnimationError, match=words):
            view_data(broken)


def test_a_sphere_is_drawn_as_three_great_circles():
    fake = SimpleNamespace(dim=3, extra={"min_distance": (("time",), np.ones(2))},
                           attrs={"separation": 1.0, "obstacles": [
                               {"center": [1.0, 2.0, 3.0], "radius": 0.5, "frame": "moving"}]})
    (ob,) = obstacle_loops(fake)
    assert ob.moving and len(ob.loops) == 3
    for loop, flat in zip(ob.loops, (2, 1, 0), strict=True):
        np.testing.assert_allclose(np.linalg.norm(loop - [1.0, 2.0, 3.0], axis=1), 0.5)
        np.testing.assert_allclose(loop[:, flat], [1.0, 2.0, 3.0][flat])
