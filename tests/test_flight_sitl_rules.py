"""The autopilots' rules that ``coopgvf sitl`` models (docs/mavlink.md, "the rules"), each
checked on the test vehicle itself, without a link: ArduPlane's GUIDED attitude target
(pitch attitude, thrust gate, TECS-like throttle), DO_CHANGE_SPEED, the guided timeout, the
GCS failsafe; the per-vehicle sequence numbers, the parameter protocol and the message
intervals."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.errors import CoopGVFError
from coopgvf.flight.link import mavutil, quaternion
from coopgvf.flight.sitl.param_protocol import answer_params
from coopgvf.flight.sitl.params import ParamStore, parse_param_option
from coopgvf.flight.sitl.streams import Streams
from coopgvf.flight.sitl.transport import Link
from coopgvf.scenario import load_scenario

ml = mavutil().mavlink


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("escort-c172")


def _plane(scenario, **kw):
    from coopgvf.flight.sitl.vehicles import vehicles_of

    (tv,) = vehicles_of(scenario, kw.pop("timeout", None), True, {1}, **kw)
    return tv


def _fly(tv, seconds: float, q=None, mask: int = 71, thrust: float = 0.0, every: int = 10):
    for k in range(round(seconds / tv.dt)):
        if q is not None and k % every == 0:
            tv.on_attitude_target(q, mask, thrust)
        tv.outer()
        tv.advance()


def test_a_pitch_of_zero_is_a_pitch_attitude_and_sinks(scenario):
    """ArduPlane holds the target's pitch as an attitude: 0 puts the nose on the horizon,
    below the cruise angle of attack, and the aircraft sinks; the idealised vehicle reads it
    as a flight-path angle and holds its height."""
    out = {}
    for ideal in (False, True):
        tv = _plane(scenario, ideal=ideal)
        try:
            tv.set_mode("GUIDED", "test")
            z0 = float(tv.plane.measure().position[2])
            _fly(tv, 20.0, quaternion(0.0, 0.0, 0.0))
            out[ideal] = (float(tv.plane.measure().position[2]) - z0,
                          tv.plane["attitude/theta-rad"])
        finally:
            tv.close()
    sink, pitch = out[False]
    assert abs(pitch) < math.radians(1.5) and sink < -10.0  # held nose level, 10+ m lower
    assert abs(out[True][0]) < 3.0


def test_thrust_is_used_only_with_its_bit_clear_and_trim_throttle_above_1(scenario):
    for mask, trim, forced in ((7, 45.0, True), (71, 45.0, False), (7, 1.0, False)):
        tv = _plane(scenario, params=[(1, "TRIM_THROTTLE", trim)])
        try:
            tv.set_mode("GUIDED", "test")
            _fly(tv, 1.0, quaternion(0.0, tv.plane.trim_pitch, 0.0), mask, 0.93)
            kind, _, _, throttle = tv.inner_commands()
            assert kind == "attitude"
            assert (throttle == pytest.approx(0.93)) if forced else throttle is None
        finally:
            tv.close()


def test_tecs_throttle_fights_a_climb_by_pitch(scenario):
    """With the thrust ignored, the throttle comes from the height and speed demands of the
    guided entry: a climb commanded by pitch alone is met with less throttle."""
    tv = _plane(scenario)
    try:
        tv.set_mode("GUIDED", "test")
        _fly(tv, 2.0, quaternion(0.0, tv.plane.trim_pitch, 0.0))
        level = tv.plane["fcs/throttle-cmd-norm"]
        _fly(tv, 15.0, quaternion(0.0, tv.plane.trim_pitch + math.radians(5), 0.0))
        assert tv.plane["fcs/throttle-cmd-norm"] < level - 0.05
        assert float(tv.plane.measure().position[2]) > tv.h_dem + 10  # it did climb
    finally:
        tv.close()


def test_do_change_speed_within_the_airspeed_limits_only_each_said(scenario):
    tv = _plane(scenario, params=[(1, "AIRSPEED_MIN", 35.0), (1, "AIRSPEED_MAX", 48.0)])
    try:
        tv.set_mode("GUIDED", "test")
        assert tv.airspeed_cmd == tv.params["AIRSPEED_CRUISE"]
        tv.change_speed(0, 45.0)
        assert tv.airspeed_cmd == 45.0 and tv.texts == ["Set airspeed 45 m/s"]
        for speed in (34.9, 48.1, 60.0):  # ignored, and no text
            tv.change_speed(0, speed)
        assert tv.airspeed_cmd == 45.0 and len(tv.texts) == 1
        tv.change_speed(1, 20.0)
        assert tv.airspeed_cmd == 45.0 and tv.texts[-1] == "Set groundspeed 20"
    finally:
        tv.close()


def test_after_the_guided_timeout_it_stays_guided_and_loiters(scenario):
    tv = _plane(scenario, timeout=0.5)
    try:
        tv.set_mode("GUIDED", "test")
        _fly(tv, 0.4, quaternion(0.3, tv.plane.trim_pitch, 0.0))
        assert tv.inner_commands()[0] == "attitude"
        _fly(tv, 15.0)  # 650 m of flight
        assert tv.mode == "GUIDED" and tv.loitering
        assert "loiters in GUIDED (no attitude target for 0.5 s)" in tv.events[-1]
        # around the guided point: within two turn radii of it (190 m at 45 degrees of bank)
        pos = tv.plane.measure().position
        assert math.hypot(pos[0] - tv.center[0], pos[1] - tv.center[1]) < 450
    finally:
        tv.close()


def test_gcs_failsafe_only_when_enabled_and_the_gcs_falls_silent(scenario):
    for enabled in (0, 1):
        tv = _plane(scenario, params=[(1, "FS_GCS_ENABL", enabled), (1, "SYSID_MYGCS", 200)])
        try:
            tv.set_mode("GUIDED", "test")
            q = quaternion(0.0, tv.plane.trim_pitch, 0.0)
            _fly(tv, 6.0, q)  # no GCS heartbeat ever: ArduPlane waits for a first one
            assert tv.mode == "GUIDED"
            for _ in range(3):
                tv.on_heartbeat(255)  # not SYSID_MYGCS: does not count
                tv.on_heartbeat(200)
                _fly(tv, 1.0, q)
            tv.on_heartbeat(201)
            _fly(tv, 5.5, q)
            assert tv.mode == ("RTL" if enabled else "GUIDED")
            if enabled:
                assert "GCS failsafe: no HEARTBEAT from system 200 for 5 s" in tv.events[-1]
        finally:
            tv.close()


def test_params_have_ardupilot_names_and_are_validated():
    store = ParamStore("ArduPlane", 2)
    assert store["AIRSPEED_MIN"] == 9.0 and store["TRIM_THROTTLE"] == 45.0
    assert store["GUIDED_TIMEOUT"] == 3.0 and store["SYSID_MYGCS"] == 255
    store.set("AIRSPEED_MIN", 20)
    assert store["AIRSPEED_MIN"] == 20.0
    for name, value, why in (("AIRSPEED_MIN", math.nan, "in [5, 100], got nan"),
                             ("AIRSPEED_MIN", 1e6, "in [5, 100], got 1000000"),
                             ("FS_GCS_ENABL", 0.5, "an integer in [0, 2]"),
                             ("NOPE", 1.0, "vehicle 2 has no parameter 'NOPE'")):
        with pytest.raises(CoopGVFError, match=why.replace("[", r"\[").replace("]", r"\]")):
            store.set(name, value)
    assert parse_param_option("2:airspeed_min=20") == (2, "AIRSPEED_MIN", 20.0)
    for bad in ("2AIRSPEED_MIN=20", "x:A=1", "2:A=nan"):
        with pytest.raises(CoopGVFError, match="--param"):
            parse_param_option(bad)


class _Conn:
    def __init__(self):
        self.mav = ml.MAVLink(None, srcSystem=1, srcComponent=1)
        self.written: list[bytes] = []

    def write(self, data):
        self.written.append(bytes(data))


class _Vehicle:
    def __init__(self, sysid):
        self.sysid, self.t = sysid, 0.0
        self.params = ParamStore("ArduPlane", sysid)


def _decoded(conn):
    parser = ml.MAVLink(None)
    return [m for chunk in conn.written for m in parser.parse_buffer(chunk) or ()]


def test_each_vehicle_has_its_own_sequence_numbers():
    conn = _Conn()
    link = Link([conn], 0.0, 0, {})
    a, b = _Vehicle(1), _Vehicle(2)
    for _ in range(300):
        for v in (a, b):
            link.send(v, conn.mav.heartbeat_encode(1, 3, 0, 0, 0))
    link.flush()
    seqs: dict[int, list[int]] = {}
    for m in _decoded(conn):
        seqs.setdefault(m.get_srcSystem(), []).append(m.get_seq())
    assert seqs[1] == [k % 256 for k in range(300)] == seqs[2]


def test_parameter_protocol():
    conn = _Conn()
    link = Link([conn], 0.0, 0, {})
    tv = _Vehicle(3)
    names = tv.params.names()
    answer_params(link, tv, ml.MAVLink_param_request_list_message(3, 1))
    got = _decoded(conn)
    assert [m.param_id for m in got] == names
    assert {m.param_count for m in got} == {len(names)} and [m.param_index for m in got] == \
        list(range(len(names)))
    conn.written.clear()
    first = tv.params[names[0]]
    answer_params(link, tv, ml.MAVLink_param_request_read_message(3, 1, b"AIRSPEED_MAX", -1))
    answer_params(link, tv, ml.MAVLink_param_request_read_message(3, 1, b"", 0))
    answer_params(link, tv, ml.MAVLink_param_set_message(3, 1, b"AIRSPEED_MIN", 20.0, 9))
    answer_params(link, tv, ml.MAVLink_param_set_message(3, 1, b"AIRSPEED_MIN", 1e9, 9))
    got = _decoded(conn)
    assert [(m.param_id, m.param_value) for m in got] == [
        ("AIRSPEED_MAX", 22.0), (names[0], first), ("AIRSPEED_MIN", 20.0),
        ("AIRSPEED_MIN", 20.0)]  # the refused value answered with the one held
    assert link.tally.as_dict()["refused"]


@settings(max_examples=50, deadline=None)
@given(hz=st.sampled_from([1.0, 4.0, 10.0, 25.0, 50.0]))
def test_message_intervals(hz):
    dt = 1 / 120
    s = Streams(4.0, dt)
    counts: dict[str, int] = {}
    assert s.set_interval(33, 1e6 / hz)
    assert s.set_interval(74, -1) and not s.set_interval(999, 1000) and \
        not s.set_interval(30, -5)
    for k in range(round(10 / dt)):
        for name in s.wanted(k * dt):
            counts[name] = counts.get(name, 0) + 1
    assert abs(counts["GLOBAL_POSITION_INT"] - 10 * hz) <= 1
    assert abs(counts["ATTITUDE"] - 40) <= 1 and "VFR_HUD" not in counts
    assert s.set_interval(74, 0)  # back to the default
    assert s.interval["VFR_HUD"] == pytest.approx(0.25)


def test_sitl_reports_ardupilotmega_for_its_aircraft(scenario):
    tv = _plane(scenario)
    try:
        assert tv.heartbeat(ml, ml.MAVLink(None)).autopilot == ml.MAV_AUTOPILOT_ARDUPILOTMEGA
    finally:
        tv.close()


@pytest.mark.parametrize(("param", "expected"), [
    ("1:AIRSPEED_MIN=1e6", "parameter AIRSPEED_MIN must be a number in [5, 100], got 1000000.0"),
    ("1:NO_SUCH=1", "vehicle 1 has no parameter 'NO_SUCH'"),
    ("9:AIRSPEED_MIN=20", "--param 9:AIRSPEED_MIN=20: agent 9 is not served"),
    ("AIRSPEED_MIN=20", "--param: expected AGENT:NAME=VALUE"),
])
def test_sitl_param_errors_are_one_line(param, expected, capsys):
    from coopgvf.cli import main

    code = main(["sitl", "escort-c172", "--mavlink", "udpout:127.0.0.1:9", "--agent", "1",
                 "--param", param, "--duration", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and expected in err[0], err


def test_guided_change_altitude_moves_tecs_height_demand_and_the_aircraft_follows(scenario):
    """ArduPlane's ``MAV_CMD_GUIDED_CHANGE_ALTITUDE`` (COMMAND_INT): TECS's height demand
    slews to the new height at the given rate, the throttle follows it while the attitude is
    forced at the trim pitch; denied for a height of 0 and another frame, failed outside
    GUIDED, and a non-finite height refused by the gate; the speed command denied outside the
    airspeed limits."""
    from coopgvf.flight.sitl.commands import handle

    mu = mavutil()
    tv = _plane(scenario)
    conn = _Conn()
    link = Link([conn], 0.0, 0, {})

    def command_int(command, frame, z, p1=0.0, p2=0.0, p3=0.0):
        conn.written.clear()
        handle(mu, link, {1: tv}, ml.MAVLink_command_int_message(
            1, 1, frame, command, 0, 0, p1, p2, p3, 0.0, 0, 0, z))
        link.flush()
        (ack,) = [m for m in _decoded(conn) if m.get_type() == "COMMAND_ACK"]
        return ack.result

    try:
        assert command_int(43001, 3, 700.0) == ml.MAV_RESULT_FAILED  # not in GUIDED yet
        tv.set_mode("GUIDED", "test")
        z0 = tv.h_dem
        assert command_int(43001, 3, 0.0) == ml.MAV_RESULT_DENIED
        assert command_int(43001, 6, z0 + 40.0) == ml.MAV_RESULT_DENIED
        assert command_int(43001, 3, float("nan")) == ml.MAV_RESULT_DENIED
        assert tv.alt_target is None and link.tally.as_dict()["refused"]
        assert command_int(43000, 0, 0.0, 0.0, 500.0) == ml.MAV_RESULT_DENIED
        assert command_int(43001, 3, z0 + 40.0, p3=4.0) == ml.MAV_RESULT_ACCEPTED
        _fly(tv, 5.0, quaternion(0.0, tv.plane.trim_pitch, 0.0))
        assert tv.h_dem == pytest.approx(z0 + 20.0, abs=0.1)  # 4 m/s for 5 s
        _fly(tv, 25.0, quaternion(0.0, tv.plane.trim_pitch + math.radians(3), 0.0))
        assert tv.h_dem == pytest.approx(z0 + 40.0)
        assert float(tv.plane.measure().position[2]) > z0 + 25.0  # it climbed towards it
    finally:
        tv.close()
