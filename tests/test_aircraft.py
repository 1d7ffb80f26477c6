"""JSBSim aircraft flown by the guidance: autopilot step responses, the loop, geodesy, wind,
errors (coopgvf.model.flight_dynamics, coopgvf.engine.jsbsim_flight)."""

from __future__ import annotations

import math
import os

import numpy as np
import pymap3d
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.engine.flight_measures import flight_metrics
from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.model.flight_dynamics import (
    JSBSimAircraft,
    WindEstimator,
    air_commands,
    available_aircraft,
    command_in_wind,
)
from coopgvf.model.flight_dynamics.airframe import FT
from coopgvf.model.flight_dynamics.step_responses import step_response
from coopgvf.model.geodesy import LocalFrame
from coopgvf.scenario import load_scenario, load_text
from coopgvf.scenario.runner import run_jsbsim, run_with_log

# JSBSim flights: trims, step responses, escorts
pytestmark = pytest.mark.slow

FRAME = LocalFrame(43.2, 5.3, 0.0)


# ----------------------------------------------------------------------------- autopilot


@pytest.mark.parametrize(
    ("loop", "amplitude", "band", "max_overshoot", "max_settling"),
    [
        # the figures docs/real-dynamics.md states, with a small margin
        ("roll", 0.2, 0.05, 0.08, 1.0),
        ("roll", -0.4, 0.05, 0.08, 1.5),
        ("climb_rate", 2.0, 0.10, 0.12, 5.0),
        ("climb_rate", -2.0, 0.10, 0.12, 5.0),
        ("airspeed", 5.0, 0.10, 0.10, 5.0),
        ("airspeed", -5.0, 0.10, 0.10, 6.0),
    ],
)
def test_step_responses_on_jsbsim(loop, amplitude, band, max_overshoot, max_settling):
    t, y, m = step_response(loop, amplitude, band=band)
    assert m.overshoot <= max_overshoot, m
    assert m.settling_time <= max_settling, m
    assert abs(m.final / amplitude - 1.0) < band
    assert np.all(np.abs(y[t < 1.0]) < 0.05 * abs(amplitude))  # trimmed before the step


def test_roll_holds_a_coordinated_turn():
    """A held bank with the rudder from sideslip: the sideslip stays small."""
    with JSBSimAircraft("c172x", FRAME, [0.0, 0.0, 600.0], 0.0, 42.0) as plane:
        from coopgvf.model.flight_dynamics import Autopilot

        pilot = Autopilot(plane)
        beta = []
        for _ in range(round(15.0 / plane.dt)):
            state = plane.attitude()
            plane.controls(*pilot.update(state, 0.3, 0.0, plane.trim_airspeed))
            plane.step()
            beta.append(state[5])
        m = plane.measure()
        rate = plane["velocities/psidot-rad_sec"]
    assert abs(m.roll - 0.3) < 0.01
    assert np.max(np.abs(beta[len(beta) // 2:])) < 0.01
    # the coordinated turn: psidot = g tan(phi) / V
    assert rate == pytest.approx(9.80665 * math.tan(0.3) / m.airspeed, rel=0.05)


# ----------------------------------------------------------------------------- JSBSim


def test_jsbsim_is_silent_and_leaves_no_file(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    plane = JSBSimAircraft("c172x", FRAME, [100.0, 200.0, 600.0], 0.5, 40.0)
    for _ in range(120):
        plane.step()
    private = plane._tmp
    plane.close()
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert os.listdir(tmp_path) == []
    assert not os.path.exists(private)


def test_trimmed_start_matches_the_request():
    with JSBSimAircraft("c172x", FRAME, [300.0, -200.0, 650.0], math.radians(30), 45.0) as p:
        m = p.measure()
        # JSBSim starts at h-sl, its sea level within millimetres of the WGS84 ellipsoid
        np.testing.assert_allclose(m.position, [300.0, -200.0, 650.0], atol=0.01)
        assert m.airspeed == pytest.approx(45.0, abs=1e-6)
        assert m.heading == pytest.approx(math.radians(30), abs=1e-9)
        course = math.atan2(m.velocity[1], m.velocity[0])
        assert course == pytest.approx(math.radians(30), abs=2e-4)  # the curvature only
        for _ in range(240):
            p.step()
        # trimmed: two seconds later still level and at speed
        m = p.measure()
        assert abs(m.velocity[2]) < 0.05 and abs(m.airspeed - 45.0) < 0.05


def test_unknown_aircraft_lists_the_shipped_ones():
    with pytest.raises(CoopGVFError, match=r"unknown JSBSim aircraft 'c999'.*c172x.*J3Cub"):
        JSBSimAircraft("c999", FRAME, [0.0, 0.0, 600.0], 0.0, 40.0)
    assert {"c172x", "c172p", "c182", "J3Cub"} <= set(available_aircraft())


def test_trim_failure_is_one_line_naming_aircraft_speed_altitude():
    with pytest.raises(CoopGVFError) as info:
        JSBSimAircraft("J3Cub", FRAME, [0.0, 0.0, 600.0], 0.0, 60.0)
    msg = str(info.value)
    assert "\n" not in msg
    assert "'J3Cub'" in msg and "60 m/s" in msg and "600.0 m altitude" in msg


# ----------------------------------------------------------------------------- geodesy


@settings(max_examples=60, deadline=None)
@given(lat=st.floats(-80, 80), lon=st.floats(-179, 179), alt=st.floats(-100, 3000),
       e=st.floats(-5e3, 5e3), n=st.floats(-5e3, 5e3), u=st.floats(-500, 2000))
def test_geodetic_round_trip(lat, lon, alt, e, n, u):
    frame = LocalFrame(lat, lon, alt)
    la, lo, h = frame.to_geodetic([e, n, u])
    np.testing.assert_allclose(frame.to_enu(la, lo, h), [e, n, u], atol=1e-6)


def test_geodesy_against_pymap3d_and_jsbsim():
    frame = LocalFrame(47.0, 8.0, 500.0)
    la, lo, h = frame.to_geodetic([1000.0, 2000.0, 100.0])
    ref = pymap3d.enu2geodetic(1000.0, 2000.0, 100.0, 47.0, 8.0, 500.0)
    np.testing.assert_allclose([la, lo, h], ref, rtol=0, atol=1e-9)
    # 2 km north is 0.018 deg of latitude; 1 km east at 47 N is 0.0132 deg of longitude
    assert la == pytest.approx(47.0 + 2000.0 / 111_180.0, abs=2e-5)
    assert lo == pytest.approx(8.0 + 1000.0 / (111_320.0 * math.cos(math.radians(47))), abs=3e-5)
    # JSBSim's own geodetic position and height (WGS84) agree with pymap3d's
    with JSBSimAircraft("c172x", frame, [1000.0, 2000.0, 100.0], 0.0, 40.0) as plane:
        assert plane["position/lat-geod-deg"] == pytest.approx(la, abs=1e-9)
        assert plane["position/long-gc-deg"] == pytest.approx(lo, abs=1e-9)
        assert plane["position/geod-alt-ft"] * FT == pytest.approx(h, abs=0.01)
        np.testing.assert_allclose(plane.measure().position, [1000.0, 2000.0, 100.0],
                                   atol=0.01)


# ----------------------------------------------------------------------------- wind


def test_air_commands_reduce_to_the_fixed_wing_in_calm_air():
    v, roll = air_commands(38.0, 1.0, -0.08, 0.3, 0.3, 38.0, np.zeros(3), gravity=9.80665)
    assert v == pytest.approx(math.hypot(38.0, 1.0))
    assert roll == pytest.approx(math.atan(38.0 * -0.08 / 9.80665))


def test_air_commands_cancel_a_head_wind():
    # course east at 30 m/s ground speed into a 5 m/s wind from the east: 35 m/s of air
    v, _ = air_commands(30.0, 0.0, 0.0, 0.0, 0.0, 30.0, np.array([-5.0, 0.0, 0.0]),
                        gravity=9.80665)
    assert v == pytest.approx(35.0)


@settings(max_examples=60, deadline=None)
@given(speed=st.floats(20.0, 60.0), climb=st.floats(-4.0, 4.0), turn=st.floats(-0.3, 0.3),
       course=st.floats(-3.2, 3.2), crab=st.floats(-0.5, 0.5),
       wind=st.lists(st.floats(-15.0, 15.0), min_size=3, max_size=3))
def test_command_in_wind_is_the_wind_triangle_within_the_limits(speed, climb, turn, course,
                                                                crab, wind):
    """The on-board commands of the JSBSim loop and of coopgvf fly: air_commands of the
    command's horizontal ground speed and the measured one, then the aircraft's limits."""
    w = np.array(wind)
    heading = course + crab
    ground = [38.0 * math.cos(course) + 1.0, 38.0 * math.sin(course), 0.5]
    limits = {"v_min": 30.0, "v_max": 55.0, "bank_max": 0.52}
    air, roll = command_in_wind(speed, climb, turn, course, heading, ground, w, **limits,
                                gravity=9.80665)
    want_air, want_roll = air_commands(math.sqrt(max(speed**2 - climb**2, 0.0)), climb, turn,
                                       course, heading, math.hypot(ground[0], ground[1]), w,
                                       gravity=9.80665)
    assert air == min(max(want_air, 30.0), 55.0)
    assert roll == min(max(want_roll, -0.52), 0.52)
    if abs(climb) < speed and not np.any(w):  # calm air: the fixed-wing's own commands
        assert air == pytest.approx(min(max(speed, 30.0), 55.0))


def test_wind_estimate_follows_a_steady_wind():
    est = WindEstimator(tau=1.0)
    w = np.array([3.0, -4.0, 0.0])
    heading = 0.7
    for _ in range(500):
        ground = 30.0 * np.array([math.cos(heading), math.sin(heading), 0.0]) + w
        out = est.update(ground, 30.0, heading, 0.02)
    np.testing.assert_allclose(out, w, atol=1e-9)


# ----------------------------------------------------------------------------- scenarios


def _escort(*sets: str):
    return load_scenario("escort-c172", list(sets))


def test_jsbsim_in_a_2d_scenario_is_refused():
    with pytest.raises(ScenarioError, match=r"agents\.0\.model.*'jsbsim' is 3-D only.*2-D"):
        load_scenario("paper-2d", ["agents.0.model=jsbsim", "agents.0.aircraft=c172x"])


def test_unknown_aircraft_in_a_scenario():
    with pytest.raises(ScenarioError, match=r"agents\.1\.aircraft.*'c999'.*c172x"):
        _escort("agents.1.aircraft=c999")


def test_wind_faster_than_v_min_is_refused():
    with pytest.raises(ScenarioError, match=r"environment\.wind.*31 m/s.*v_min \(agent 1\) = 30"):
        _escort("environment.wind=[31.0, 0.0, 0.0]")


def test_sections_need_jsbsim_agents():
    with pytest.raises(ScenarioError, match=r"origin: \[origin\] applies"):
        load_scenario("paper-3d", ["origin.latitude=10.0"])


def test_short_calm_escort_converges(tmp_path, monkeypatch, capfd):
    """40 s of the built-in: the four aircraft close on the path and on their slots."""
    monkeypatch.chdir(tmp_path)
    r = run_jsbsim(_escort("t_end=40"))
    assert r.success
    assert os.listdir(tmp_path) == []
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    pe, ce = r.path_error, np.abs(r.coordination_error)
    assert np.all(pe[-1] < 0.25 * pe[0])          # 190-280 m at the start
    assert np.max(pe[-1]) < 60.0
    assert np.max(ce[-1]) < 0.2 * np.max(ce[0])   # 7-9 (s of theta) at the start
    ex = r.extra
    assert r.attrs["theta_period"] == pytest.approx(2 * math.pi / 0.065)
    for key in ("latitude", "longitude", "altitude", "roll", "pitch", "yaw", "airspeed",
                "roll_command", "airspeed_command", "climb_rate_command", "wind_estimate"):
        assert np.all(np.isfinite(ex[key][1])), key
    # the geodetic series agree with the positions in {I}
    frame = LocalFrame(43.2, 5.3, 0.0)
    enu = frame.to_enu(ex["latitude"][1], ex["longitude"][1], ex["altitude"][1])
    np.testing.assert_allclose(enu, r.position, atol=1e-6)
    # the autopilot tracks the commands: roll within a few degrees after the transient
    late = r.t > 20
    assert np.max(np.abs(ex["roll"][1][late] - ex["roll_command"][1][late])) < 0.05
    assert np.max(np.abs(ex["roll"][1])) <= 0.52 + 0.05
    # the measures of docs/real-dynamics.md
    m = flight_metrics(r, window=10.0)
    assert m["size_m"] == pytest.approx(1400.0, rel=1e-3)  # the loop's long axis
    assert m["path_error_max_m"] == pytest.approx(np.max(pe[r.t >= 30.0]))
    assert m["coordination_max_pct_lap"] == pytest.approx(
        100 * np.max(ce[r.t >= 30.0]) / (2 * math.pi / 0.065))
    assert m["reach_s"] is None  # 40 s is too short to reach 2 % (28 m)
    assert 0.1 < m["roll_rms_rad"] < 0.3


def test_velocity_in_i_agrees_with_jsbsim_ned():
    """The ground velocity from JSBSim's ECEF velocity equals its local NED velocity rotated
    into {I} (the axes differ by the curvature between the aircraft and the origin)."""
    with JSBSimAircraft("c172x", FRAME, [3000.0, -2000.0, 600.0], 1.0, 45.0) as plane:
        for _ in range(60):
            plane.step()
        m = plane.measure()
        ned = FRAME.local_to_enu_vector(m.latitude, m.longitude,
                                        plane["velocities/v-east-fps"] * FT,
                                        plane["velocities/v-north-fps"] * FT,
                                        -plane["velocities/v-down-fps"] * FT)
    np.testing.assert_allclose(m.velocity, ned, atol=1e-6)


def test_ecef_to_enu_is_pymap3d():
    frame = LocalFrame(-33.9, 151.2, 40.0)
    pts = np.array(pymap3d.geodetic2ecef([-33.91, -33.89], [151.19, 151.22], [10.0, 900.0])).T
    ref = np.array(pymap3d.ecef2enu(pts[:, 0], pts[:, 1], pts[:, 2], -33.9, 151.2, 40.0)).T
    np.testing.assert_allclose(frame.ecef_to_enu(pts), ref, atol=1e-6)


def test_wind_estimate_against_jsbsim_true_wind():
    """Flying a steady turn in an 8 m/s wind, the aircraft's own estimate (GNSS velocity
    minus airspeed along the heading, filtered) finds JSBSim's wind within 0.5 m/s."""
    wind = np.array([6.0, -5.29, 0.0])
    from coopgvf.model.flight_dynamics import Autopilot

    with JSBSimAircraft("c172x", FRAME, [0.0, 0.0, 600.0], 0.0, 42.0, wind=wind) as plane:
        pilot, est = Autopilot(plane), WindEstimator(tau=5.0)
        errors = []
        for k in range(round(60.0 / plane.dt)):
            plane.controls(*pilot.update(plane.attitude(), 0.25, 0.0, 42.0))
            plane.step()
            if k % 2 == 0:
                m = plane.measure()
                w = est.update(m.velocity, m.airspeed, m.heading, 2 * plane.dt)
                if m.t > 20.0:
                    errors.append(np.linalg.norm(w[:2] - plane.true_wind()[:2]))
        # the wind is steady in the aircraft's local axes: in {I} it turns with the curvature
        np.testing.assert_allclose(plane.true_wind(), wind, atol=0.01)
    assert max(errors) < 0.5


@pytest.mark.parametrize(("turbulence", "bound"), [("none", 0.05), ("moderate", 1.0)])
def test_air_data_wind_estimate_against_jsbsim_true_wind(turbulence, bound):
    """With the air data (airspeed, angle of attack, sideslip) and the attitude, the
    estimate finds JSBSim's wind in all three axes: the steady wind in a banked turn to
    a few cm/s (the airspeed and heading alone: 0.5 m/s), and the gusts of moderate
    turbulence through the 0.3 s filter to under 1 m/s RMS."""
    from coopgvf.model.flight_dynamics import Autopilot
    from coopgvf.model.flight_dynamics.air_data import air_velocity

    wind = np.array([6.0, -5.29, 0.0])
    with JSBSimAircraft("c172x", FRAME, [0.0, 0.0, 600.0], 0.0, 42.0, wind=wind,
                        turbulence=turbulence, seed=2) as plane:
        pilot, est = Autopilot(plane), WindEstimator(tau=0.3)
        errors = []
        for k in range(round(40.0 / plane.dt)):
            plane.controls(*pilot.update(plane.attitude(), 0.25, 0.0, 42.0))
            plane.step()
            if k % 2 == 0:
                m = plane.measure()
                a = air_velocity(m.airspeed, m.alpha, m.beta, m.roll, m.pitch, m.heading)
                w = est.update_air(m.velocity, a, 2 * plane.dt)
                if m.t > 10.0:
                    errors.append(np.linalg.norm(w - plane.true_wind()))
    errors = np.array(errors)
    if turbulence == "none":
        assert errors.max() < bound
    else:
        assert math.sqrt(np.mean(errors**2)) < bound


def test_escort_in_wind_flies_the_wind_triangle():
    """30 s of escort-c172-wind without turbulence: airspeed differs from ground speed by the
    wind, and the estimate is near the true 8 m/s."""
    r = run_jsbsim(load_scenario("escort-c172-wind", ["t_end=30",
                                                        "environment.turbulence=none"]))
    ex = r.extra
    late = r.t > 15
    w = ex["wind_estimate"][1][late]
    np.testing.assert_allclose(np.mean(w, axis=0), [[8.0, 0.0, 0.0]] * 4, atol=0.6)
    assert np.max(np.abs(ex["airspeed"][1][late] - ex["speed"][1][late])) > 5.0
    assert r.attrs["wind"] == [8.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("sets", "expected"),
    [
        (["agents.0.aircraft=c999"], "unknown JSBSim aircraft 'c999'"),
        (["agents.0.v_max=90", "agents.0.initial_speed=85"], "cannot trim 'c172x'"),
        (["environment.wind=[40.0, 0.0, 0.0]"], "wind of 40 m/s is not below"),
    ],
)
def test_cli_one_line_errors(tmp_path, capsys, sets, expected):
    from coopgvf.cli import main

    args = ["run", "escort-c172", "--out", str(tmp_path / "out"), "--quiet"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1


def test_kinematic_fixed_wing_in_wind_keeps_its_course():
    """The kinematic fixed-wing's ground velocity is its air velocity plus the wind, along
    its course; unsaturated, the ground speed is the guidance's (the wind triangle)."""
    from coopgvf.scenario.environment import kinematic_twin

    twin = kinematic_twin(load_scenario("escort-c172-wind"))
    system = twin.build_system()
    np.testing.assert_allclose(system.wind, [8.0, 0.0, 0.0])
    y = system.initial_state()
    c = system.commands(0.0, y)
    calm = kinematic_twin(load_scenario("escort-c172")).build_system().commands(0.0, y)
    psi = system.headings_of(y)
    e = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    along = np.sum(c["xdot"][:, :2] * e, axis=-1)
    cross = e[:, 0] * c["xdot"][:, 1] - e[:, 1] * c["xdot"][:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)  # along the course
    air = c["xdot"][:, :2] - [8.0, 0.0]
    va = np.sqrt(np.sum(air**2, axis=-1) + c["xdot"][:, 2] ** 2)
    np.testing.assert_allclose(va, c["airspeed"], rtol=1e-9)  # air + wind = ground
    free = (c["airspeed"] > 30.0 + 1e-6) & (c["airspeed"] < 55.0 - 1e-6)
    np.testing.assert_allclose(along[free], np.hypot(*calm["xdot"][free, :2].T), rtol=1e-9)


def test_turbulence_needs_jsbsim():
    from coopgvf.scenario.environment import kinematic_twin

    data = kinematic_twin(load_scenario("escort-c172-wind")).model_dump(exclude_none=True)
    data["environment"]["turbulence"] = "moderate"
    with pytest.raises(ScenarioError, match=r"environment\.turbulence: 'moderate' needs"):
        load_text(tomli_w.dumps(data))


def test_environment_needs_aircraft():
    """A wind would be ignored by integrators (here a [ring]): refused."""
    with pytest.raises(ScenarioError, match=r"environment: \[environment\] applies"):
        load_scenario("ring-2d", ["environment.wind=[1.0, 0.0, 0.0]"])


# ----------------------------------------------------------------------------- communication


def test_ideal_communication_is_the_loop_without_it():
    """A broadcast at every guidance tick with no delay or loss, or continuous communication:
    every controller uses its neighbours' theta of the same tick, as without [communication]
    (bit for bit)."""
    plain = run_jsbsim(_escort("t_end=6"))
    for rate in ("50.0", "continuous"):
        r, log = run_with_log(_escort("t_end=6", f"communication.rate={rate}"))
        np.testing.assert_array_equal(r.position, plain.position)
        np.testing.assert_array_equal(r.theta, plain.theta)
        assert r.attrs["communication_rate_hz"] == (50.0 if rate == "50.0" else "continuous")
    summary = log.summary()
    assert summary["sent"] == summary["delivered"] == 0  # continuous: no messages
    r, log = run_with_log(_escort("t_end=6", "communication.rate=50.0"))
    # 301 ticks (0 .. 6 s), 3 edges, both directions
    assert log.summary()["sent"] == log.summary()["delivered"] == 301 * 6
    assert r.attrs["messages_sent"] == 301 * 6


def test_lossy_delayed_link_keeps_the_formation():
    """5 Hz, 200 ms and 30 % loss on every link: the four aircraft still close on their
    slots (as test_short_calm_escort_converges asks), extrapolating what they hear."""
    r, log = run_with_log(_escort(
        "t_end=40", "communication.rate=5.0", "communication.delay=0.2",
        "communication.jitter=0.05", "communication.loss=0.3", "communication.seed=3"))
    assert r.success
    s = log.summary()
    assert 0.2 < s["lost"] / s["sent"] < 0.4 and s["delivered"] > 0
    heard = log.status == 0  # delivered
    assert np.all(log.t_received[heard] - log.t_sent[heard] >= 0.2 - 1e-9)
    pe, ce = r.path_error, np.abs(r.coordination_error)
    assert np.all(pe[-1] < 0.25 * pe[0])
    assert np.max(ce[-1]) < 0.2 * np.max(ce[0])
    plain = run_jsbsim(_escort("t_end=40"))
    # the link costs little coordination against the ideal run
    assert np.max(ce[-1]) < np.max(np.abs(plain.coordination_error[-1])) + 0.5


def test_communication_with_jsbsim_writes_the_message_log(tmp_path):
    import xarray as xr

    from coopgvf.cli import main

    out = tmp_path / "out"
    assert main(["run", "escort-c172", "--out", str(out), "--quiet", "--no-figures",
                 "--set", "t_end=2", "--set", "communication.rate=10.0",
                 "--set", "communication.loss=0.5"]) == 0
    with xr.open_dataset(out / "communication.nc") as ds:
        assert ds.sizes["message"] == 21 * 6
    with xr.open_dataset(out / "results.nc") as ds:
        assert ds.attrs["communication_loss"] == 0.5


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        (["communication.rate=7.0"], r"communication\.rate: JSBSim aircraft broadcast at "
                                     r"guidance ticks.*1/control\.rate = 0\.02 s"),
        (["communication.rate=5.0", "communication.dropouts=[{agent = 2, leave = 1.0}]"],
         r"communication\.dropouts: a dropout freezes an agent in place"),
    ],
)
def test_communication_with_jsbsim_refusals(sets, match):
    with pytest.raises(ScenarioError, match=match):
        _escort(*sets)


def test_flight_metrics_of_agents_that_do_not_bank():
    """A unicycle run has a roll_command of NaN only: its RMS roll is None, without the
    warning of a mean of nothing."""
    from coopgvf.scenario.runner import run

    r = run(load_scenario("paper-2d-unicycle", ["t_end=5"]))
    assert np.all(np.isnan(r.extra["roll_command"][1]))
    m = flight_metrics(r, window=2.0)  # warnings are errors in the tests
    assert m["roll_rms_rad"] is None
    assert m["path_error_max_m"] == pytest.approx(np.max(r.path_error[r.t >= 3.0]))
