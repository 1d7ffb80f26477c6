"""Aviation's conventions in the flight outputs of aircraft, and REP 103 in their MCAP log.

results.nc of an aircraft run stores the roll positive right wing down, the pitch positive nose
up, heading and course from north clockwise (coopgvf.model.aviation); the figures and the CLI
table show degrees; flight.mcap and ``coopgvf export`` give the attitude by REP 103 (ENU
``map``, FLU body). Checked against what the positions alone say (a northbound aircraft moves
+y, a right turn turns the velocity clockwise, a climb raises z), and the MCAP decoded by
Foxglove's ``mcap`` reader and ``mcap-ros2-support`` decoder, which coopgvf does not use to
write it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from coopgvf.model.aviation import (
    CLOCKWISE_TURN,
    FROM_NORTH_CLOCKWISE,
    NOSE_UP,
    RIGHT_WING_DOWN,
    enu_yaw,
    from_north_clockwise,
    roll_right_wing_down,
)

angles = st.floats(-20.0, 20.0, allow_nan=False)


# ------------------------------------------------------------------- the conversions (fast)
@given(angles)
def test_from_north_clockwise_is_the_compass_bearing_of_the_direction(a):
    """The direction (cos a, sin a) in ENU has the bearing atan2(east, north) in [0, 2 pi)."""
    h = float(from_north_clockwise(a))
    assert 0.0 <= h < 2 * math.pi
    east, north = math.cos(a), math.sin(a)
    want = math.atan2(east, north) % (2 * math.pi)
    assert math.isclose(math.cos(h), math.cos(want), abs_tol=1e-9)
    assert math.isclose(math.sin(h), math.sin(want), abs_tol=1e-9)
    # back to ENU: the same direction
    back = float(enu_yaw(h, {"convention": FROM_NORTH_CLOCKWISE}))
    assert math.isclose(math.cos(back), east, abs_tol=1e-9)
    assert math.isclose(math.sin(back), north, abs_tol=1e-9)


def test_compass_points():
    north, east, south, west = math.pi / 2, 0.0, -math.pi / 2, math.pi
    got = np.degrees(from_north_clockwise([north, east, south, west, 2 * math.pi + north]))
    np.testing.assert_allclose(got, [0.0, 90.0, 180.0, 270.0, 0.0], atol=1e-9)
    assert np.isnan(from_north_clockwise(np.nan))


@given(angles)
def test_readers_take_the_variables_of_before_in_the_frame_of_i(a):
    """No ``convention`` attribute: a heading of {I} is kept, a roll of before (positive left
    wing down) is negated; with the attribute, a roll positive right wing down is kept."""
    assert float(enu_yaw(a, {})) == a
    assert float(enu_yaw(a, {"convention": "something else"})) == a
    assert float(roll_right_wing_down(a, {"units": "rad"})) == -a
    assert float(roll_right_wing_down(a, {"convention": RIGHT_WING_DOWN})) == a


# ------------------------------------------------------------------- a JSBSim escort (slow)
@pytest.fixture(scope="module")
def escort(tmp_path_factory):
    """30 s of escort-c172 on JSBSim (right turns: the robots go clockwise round the loop,
    climbing to the path's height), written as a run folder and read back."""
    from coopgvf.cli import main as coopgvf_main

    out = tmp_path_factory.mktemp("escort") / "run"
    code = coopgvf_main(["run", "escort-c172", "--out", str(out), "--set", "t_end=30",
                         "--no-figures", "--quiet"])
    assert code == 0
    with xr.open_dataset(out / "results.nc", engine="netcdf4") as ds:
        ds = ds.load()
    return out, ds


def _velocity(ds):
    """``(n_t - 2, N, 3)`` velocities in {I} by central differences of the positions, and
    the samples they belong to."""
    x, t = ds["position"].values, ds["time"].values
    return (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None, None], slice(1, -1)


def _turn_rate(v, acc):
    """The rate of the horizontal velocity's direction, counter-clockwise positive."""
    cross = v[..., 0] * acc[..., 1] - v[..., 1] * acc[..., 0]
    return cross / np.sum(v[..., :2] ** 2, axis=-1)


@pytest.mark.slow
def test_aircraft_results_are_in_aviation_conventions(escort):
    """The course is the bearing of the velocity (a northbound aircraft 0, an eastbound one
    90 degrees), the roll of a right turn is positive (right wing down), as its command and
    the turn rate command, and each variable says its convention."""
    _, ds = escort
    assert ds["heading"].attrs["convention"] == FROM_NORTH_CLOCKWISE
    assert ds["yaw"].attrs["convention"] == FROM_NORTH_CLOCKWISE
    assert ds["roll"].attrs["convention"] == RIGHT_WING_DOWN
    assert ds["roll_command"].attrs["convention"] == RIGHT_WING_DOWN
    assert ds["pitch"].attrs["convention"] == NOSE_UP
    assert ds["turn_rate_command"].attrs["convention"] == CLOCKWISE_TURN
    v, mid = _velocity(ds)
    course = ds["heading"].values[mid]
    assert np.all((course >= 0) & (course < 2 * math.pi))
    bearing = np.arctan2(v[..., 0], v[..., 1])  # atan2(east, north)
    diff = np.angle(np.exp(1j * (course - bearing)))
    assert np.max(np.abs(diff)) < 0.02
    # some aircraft fly north-ish and some east-ish: the compass points, not only a formula
    north = np.abs(v[..., 0]) < 0.2 * np.abs(v[..., 1])
    east = np.abs(v[..., 1]) < 0.2 * np.abs(v[..., 0])
    assert north.any() and east.any()
    northbound = north & (v[..., 1] > 0)
    eastbound = east & (v[..., 0] > 0)
    assert northbound.any() and eastbound.any()
    assert np.all(np.degrees(np.minimum(course[northbound], 2 * math.pi - course[northbound]))
                  < 12)
    assert np.all(np.abs(np.degrees(course[eastbound]) - 90) < 12)
    # a right turn (the velocity turns clockwise: its cross product with the acceleration
    # points down) banks right wing down: a positive roll
    t = ds["time"].values[mid]
    acc = np.gradient(v, t, axis=0)
    turn = _turn_rate(v, acc)
    roll = ds["roll"].values[mid]
    steady = (t[:, None] > 10) & (np.abs(turn) > 0.03)
    assert steady.sum() > 100
    assert np.all(np.sign(roll[steady]) == -np.sign(turn[steady]))
    assert np.mean(roll[steady & (turn < 0)]) > math.radians(8)  # the escort's right turns
    cmd = ds["roll_command"].values[mid]
    assert np.all(np.sign(cmd[steady]) == -np.sign(turn[steady]))
    assert np.all(np.sign(ds["turn_rate_command"].values[mid][steady]) == -np.sign(turn[steady]))
    # the nose's heading is within the sideslip of the course in calm air
    yaw_diff = np.angle(np.exp(1j * (ds["yaw"].values - ds["heading"].values)))
    assert np.max(np.abs(yaw_diff[ds["time"].values > 5])) < math.radians(3)


@pytest.mark.slow
def test_flight_figure_and_table_show_degrees(escort, capsys):
    """The flight figure's attitude panels are in degrees, positive right wing down; the run's
    table gives the RMS roll in degrees, and summary.json has both."""
    import json

    from coopgvf.cli import main as coopgvf_main
    from coopgvf.outputs.figures.panels import plot_flight
    from coopgvf.scenario.runner import load_run

    out, ds = escort
    result = load_run(out)
    fig = plot_flight(result)
    axes = fig.axes
    assert axes[0].get_ylabel() == "roll (deg, right wing down)"
    assert axes[1].get_ylabel() == "pitch (deg, nose up)"
    line = axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(line, np.degrees(ds["roll"].values[:, 0]))
    summary = json.loads((out / "summary.json").read_text())["closed_path"]
    assert summary["roll_rms_deg"] == pytest.approx(math.degrees(summary["roll_rms_rad"]))
    code = coopgvf_main(["run", "escort-c172", "--out", str(out.parent / "again"), "--set",
                         "t_end=2", "--no-figures"])
    assert code == 0
    table = capsys.readouterr().out
    assert "RMS roll, last" in table and "(deg)" in table


def _decoded_poses(path, topic):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, d) for _, _, m, d in
                reader.iter_decoded_messages(topics=[topic], log_time_order=True)]


def _matrix(q):
    """Body-to-map rotation of a quaternion ``(x, y, z, w)``, written out by hand."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@pytest.mark.slow
def test_mcap_attitudes_follow_rep_103_in_a_right_turn_and_a_climb(escort, tmp_path):
    """``coopgvf export`` of the escort, decoded by Foxglove's reader: the body x axis (FLU
    forward) points along the velocity, the right wing (-y) points down in the right turns,
    and the nose up where the aircraft climbs."""
    from coopgvf.cli import main as coopgvf_main

    out, ds = escort
    mcap = tmp_path / "escort.mcap"
    assert coopgvf_main(["export", str(out), "--out", str(mcap)]) == 0
    v, mid = _velocity(ds)
    t = ds["time"].values
    acc = np.gradient(v, t[mid], axis=0)
    turn = _turn_rate(v, acc)
    climb = v[..., 2] / np.linalg.norm(v, axis=-1)  # sine of the flight-path angle
    right_turns = climbs = 0
    for i in range(ds.sizes["agent"]):
        poses = _decoded_poses(mcap, f"/coopgvf/agent_{i + 1}/pose")
        assert len(poses) == len(t)
        mats = np.array([_matrix(p.pose.orientation) for _, p in poses])[mid]
        nose, right_wing = mats[:, :, 0], -mats[:, :, 1]
        # the nose points along the ground track (within the sideslip)
        along = np.sum(nose[:, :2] * v[:, i, :2], axis=-1) / (
            np.linalg.norm(nose[:, :2], axis=-1) * np.linalg.norm(v[:, i, :2], axis=-1))
        assert np.all(along[t[mid] > 5] > math.cos(math.radians(5)))
        right = (t[mid] > 10) & (turn[:, i] < -0.03)
        right_turns += int(right.sum())
        assert np.all(right_wing[right, 2] < -math.sin(math.radians(5)))  # right wing down
        left = (t[mid] > 10) & (turn[:, i] > 0.03)
        assert np.all(right_wing[left, 2] > math.sin(math.radians(5)))
        up = climb[:, i] > 0.03  # climbing at more than 1.7 degrees
        climbs += int(up.sum())
        assert np.all(nose[up, 2] > 0.03)  # nose above the horizon (plus the angle of attack)
    assert right_turns > 100 and climbs > 10
