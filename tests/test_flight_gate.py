"""The gate of what ``fly`` and ``sitl`` receive, its clocks and counts, the peers' bounds,
the last barrier on commands and MAVLink 2 signing, in this process (no link, no flight)."""

from __future__ import annotations

import functools
import hashlib
import math
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

os.environ["MAVLINK20"] = "1"
from coopgvf.flight.fly.commands import command_fault
from coopgvf.flight.fly.peers import PeerBounds
from coopgvf.flight.gate import (
    JUMP_S,
    MAX_SPEEDUP,
    REBOOT_AFTER,
    Tally,
    VehicleClock,
    telemetry_fault,
)
from coopgvf.flight.gate import command_fault as sitl_fault
from coopgvf.flight.link import mavutil
from coopgvf.flight.signing import SigningError, read_key, sign
from coopgvf.flight.theta import ThetaMessage
from coopgvf.model.vehicles import FixedWingModel, IntegratorModel, UnicycleModel

ml = mavutil().mavlink
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=32)


def _position(lat=43.2, lon=5.3, alt=500.0, ms=1000, hdg=0):
    return ml.MAVLink_global_position_int_message(ms, round(lat * 1e7), round(lon * 1e7),
                                                   round(alt * 1000), 0, 0, 0, 0, hdg)


@settings(max_examples=150, deadline=None)
@given(roll=ANY_FLOAT, pitch=ANY_FLOAT, yaw=ANY_FLOAT)
def test_an_attitude_passes_only_finite_and_in_range(roll, pitch, yaw):
    msg = ml.MAVLink_attitude_message(0, roll, pitch, yaw, 0.0, 0.0, 0.0)
    ok = (all(math.isfinite(x) for x in (roll, pitch, yaw)) and abs(roll) <= 2 * math.pi
          and abs(yaw) <= 2 * math.pi and abs(pitch) <= math.pi / 2 + 1e-6)
    assert (telemetry_fault(msg) is None) == ok


@settings(max_examples=150, deadline=None)
@given(airspeed=ANY_FLOAT, climb=ANY_FLOAT)
def test_a_vfr_hud_passes_only_finite_and_in_range(airspeed, climb):
    msg = ml.MAVLink_vfr_hud_message(airspeed, 40.0, 0, 50, 500.0, climb)
    ok = math.isfinite(airspeed) and 0 <= airspeed <= 350 and math.isfinite(climb) and \
        abs(climb) <= 350
    fault = telemetry_fault(msg)
    assert (fault is None) == ok
    if fault is not None:
        assert fault[0].startswith("VFR_HUD.") and "\n" not in fault[1]


@pytest.mark.parametrize(("fields", "reason"), [
    ({"lat": 95.0}, "GLOBAL_POSITION_INT.lat out of range"),
    ({"lon": -181.0}, "GLOBAL_POSITION_INT.lon out of range"),
    ({"alt": -2e6}, "GLOBAL_POSITION_INT.alt out of range"),
    ({"alt": 31000.0}, "GLOBAL_POSITION_INT.alt out of range"),
    ({"hdg": 36000}, "GLOBAL_POSITION_INT.hdg out of range"),
])
def test_positions_out_of_range(fields, reason):
    assert telemetry_fault(_position(**fields))[0] == reason
    assert telemetry_fault(_position()) is None
    assert telemetry_fault(_position(hdg=65535)) is None  # unknown heading


def test_the_clock_refuses_jumps_and_names_a_reboot():
    c = VehicleClock()
    assert c.check(10.0, 100.0) == "ok"
    c.accept(10.0, 100.0)
    assert c.check(10.0, 100.01) == "old" and c.check(9.5, 100.01) == "old"
    assert c.check(10.02, 100.01) == "ok"
    assert c.check(10.0 + JUMP_S + 1.0, 100.0) == "jump"
    # a real silence of 2 s of wall clock allows a simulation's 100x
    assert c.check(10.0 + JUMP_S + MAX_SPEEDUP * 2.0 - 1.0, 102.0) == "ok"
    assert c.check(4e6, 100.02) == "jump"
    verdicts = [c.check(0.02 * k, 100.0 + 0.01 * k) for k in range(1, REBOOT_AFTER + 1)]
    assert verdicts == ["rewind"] * (REBOOT_AFTER - 1) + ["reboot"]
    assert c.newest == 10.0  # nothing refused moved it
    c2 = VehicleClock()
    c2.accept(10.0, 0.0)
    # rewound positions that do not grow are not a clock that started again
    assert [c2.check(1.0, 0.0) for _ in range(2 * REBOOT_AFTER)] == ["rewind"] * 10


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e7, 1e7), min_size=1, max_size=50))
def test_the_clock_only_moves_forward_within_the_limit(times):
    c = VehicleClock()
    newest, at = None, 0
    for k, t in enumerate(times):  # one wall second between two positions
        if c.check(t, float(k)) == "ok":
            assert newest is None or newest < t <= newest + JUMP_S + MAX_SPEEDUP * (k - at)
            c.accept(t, float(k))
            newest, at = t, k
        assert c.newest == newest


def test_the_tally_reports_each_reason_once_every_few_seconds():
    said = []
    t = Tally(said.append, every=60.0)
    for _ in range(10_000):
        t.refuse("agent 1", "VFR_HUD.airspeed not finite", "VFR_HUD.airspeed = nan")
    t.refuse("peers", "malformed", "a theta message")
    t.ignore("peers", "not a neighbour")
    assert said == ["agent 1: refused VFR_HUD.airspeed = nan (VFR_HUD.airspeed not finite; 1 "
                    "so far)", "peers: refused a theta message (malformed; 1 so far)"]
    d = t.as_dict()
    assert d["refused"]["agent 1"] == {"refused: VFR_HUD.airspeed not finite": 10_000}
    assert d["total"] == 10_001 and d["ignored"] == {"peers": {"not a neighbour": 1}}


@functools.cache
def _bounds():
    from coopgvf.model.controller import Controller
    from coopgvf.scenario import load_scenario

    system = load_scenario("escort-c172").build_system()
    ctrls = {a: Controller.from_system(system, a, rate=50.0) for a in (1, 2)}
    return PeerBounds.of(system, (1, 2), ctrls, 1.0, 1.0), system


def test_peer_bounds_follow_from_the_scenario():
    b, system = _bounds()
    assert b.neighbours == {3}  # edges 1-2, 2-3, 3-4: only agent 3 neighbours agents 1-2
    assert b.spread == pytest.approx(8.3079, abs=1e-3)  # theta_3(0) - theta_4(0) - delta
    assert b.rate == pytest.approx(10.0 + 0.1 * 2 * b.spread)
    theta3 = float(system.thetas[2])
    assert b.fault(ThetaMessage(3, theta3 + 5.0, 1.0, 5.0), 5.2) is None
    for m, reason in [(ThetaMessage(3, 1e30, 1.0, 5.0), "theta out of range"),
                      (ThetaMessage(3, theta3, 3e38, 5.0), "thetadot out of range"),
                      (ThetaMessage(3, theta3, 1.0, 1.8e13), "send time out of window"),
                      (ThetaMessage(3, theta3, 1.0, 3.0), "send time out of window"),
                      (ThetaMessage(9, 0.0, 1.0, 5.0), "unknown agent")]:
        assert b.fault(m, 5.2)[0] == reason


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(-1e37, 1e37), rate=st.floats(-1e37, 1e37), sent=st.floats(0, 1e13),
       clock=st.floats(0, 1e4))
def test_a_held_theta_is_inside_the_bounds(theta, rate, sent, clock):
    """Whatever passes moves the consensus term by no more than a valid message can."""
    b, system = _bounds()
    if b.fault(ThetaMessage(3, theta, rate, sent), clock) is None:
        assert abs(rate) <= b.rate and abs(sent - clock) <= b.window
        assert abs(theta - float(system.thetas[2])) <= b.rate * sent + b.spread + 1.0


AIRCRAFT = FixedWingModel(v_min=30.0, v_max=55.0, bank_max=0.52, climb_rate_max=3.0)


@settings(max_examples=150, deadline=None)
@given(air=ANY_FLOAT | st.floats(25, 60), roll=ANY_FLOAT | st.floats(-0.6, 0.6),
       climb=ANY_FLOAT | st.floats(-4, 4), yaw=ANY_FLOAT | st.floats(-4, 4))
def test_the_barrier_passes_only_finite_commands_inside_the_clamps(air, roll, climb, yaw):
    ok = (all(math.isfinite(x) for x in (air, roll, climb, yaw)) and 30 <= air <= 55
          and abs(roll) <= 0.52 and abs(climb) <= 3.0)
    assert (command_fault(AIRCRAFT, "fixed-wing", (air, roll, climb), yaw) == "") == ok


def test_the_barrier_of_kinematic_vehicles():
    quad = IntegratorModel(v_max=5.0)
    assert command_fault(quad, "integrator", ([3.0, 4.0, 0.0], None), 0.0) == ""
    fast = command_fault(quad, "integrator", ([3.0, 4.0, 1.0], None), 0.0)
    assert fast == "speed 5.09902 outside [0, 5]"
    assert "not finite" in command_fault(quad, "integrator", ([math.nan, 0, 0], None), 0.0)
    rover = UnicycleModel(v_min=0.5, v_max=4.0, turn_rate_max=0.8)
    assert command_fault(rover, "unicycle", ([1.0, 0.0, 0.0], 0.5), 0.0) == ""
    assert "turn rate" in command_fault(rover, "unicycle", ([1.0, 0.0, 0.0], 0.9), 0.0)
    assert "not finite" in command_fault(rover, "unicycle", ([1.0, 0.0, 0.0], math.inf), 0.0)


def _command(command, *params):
    params = list(params) + [0.0] * (7 - len(params))
    return ml.MAVLink_command_long_message(1, 1, command, 0, *params)


@pytest.mark.parametrize(("msg", "refused"), [
    (_command(ml.MAV_CMD_DO_SET_MODE, 1, math.nan), True),
    (_command(ml.MAV_CMD_DO_SET_MODE, 1, 15.5), True),
    (_command(ml.MAV_CMD_DO_SET_MODE, 1, 15), False),
    (_command(ml.MAV_CMD_COMPONENT_ARM_DISARM, math.nan), True),
    (_command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 0.6), True),
    (_command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1), False),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 0, math.inf, -1), True),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 0, 1e9, -1), True),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 0, 20.0, -1), True),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 0, 40.0, math.nan), True),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 2, 40.0, -1), True),
    (_command(ml.MAV_CMD_DO_CHANGE_SPEED, 0, 40.0, -1), False),
    (ml.MAVLink_set_attitude_target_message(0, 1, 1, 71, [math.nan, 0, 0, 0], 0, 0, 0, 0),
     True),
    (ml.MAVLink_set_attitude_target_message(0, 1, 1, 71, [2.0, 0, 0, 0], 0, 0, 0, 0), True),
    (ml.MAVLink_set_attitude_target_message(0, 1, 1, 71, [1.0, 0, 0, 0], 0, 0, 0, 0), False),
    (ml.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0, 0, 0, 0, math.inf, 0, 0,
                                                      0, 0, 0, 0, 0), True),
])
def test_sitl_commands_checked(msg, refused):
    why = sitl_fault(msg, ml, (30.0, 55.0))
    assert bool(why) == refused, why


def test_signing_key_files(tmp_path):
    hexkey = tmp_path / "hex"
    hexkey.write_text("00" * 31 + "ff\n")
    assert read_key(hexkey) == bytes(31) + b"\xff"
    phrase = tmp_path / "phrase"
    phrase.write_text("  my passphrase \nsecond line ignored\n")
    assert read_key(phrase) == hashlib.sha256(b"my passphrase").digest()
    for content, text in [(b"", "is empty"), (b"\xff\xfe", "not UTF-8")]:
        bad = tmp_path / "bad"
        bad.write_bytes(content)
        with pytest.raises(SigningError, match=text):
            read_key(bad)
    with pytest.raises(SigningError, match="cannot read it"):
        read_key(tmp_path / "missing")


class _Conn:
    """What :func:`sign` needs of a pymavlink connection."""

    def __init__(self):
        self.mav = ml.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True

    def setup_signing(self, key, sign_outgoing, link_id, allow_unsigned_callback):
        s = self.mav.signing
        s.secret_key, s.sign_outgoing, s.link_id = key, sign_outgoing, link_id
        s.allow_unsigned_callback = allow_unsigned_callback
        import time

        s.timestamp = int((time.time() - 1420070400) * 1e5)


def test_signing_refuses_unsigned_forged_and_replayed_packets():
    key = hashlib.sha256(b"k").digest()
    sender, receiver, other = _Conn(), _Conn(), _Conn()
    refused = []
    sign(sender, key, lambda *a: None, link_id=3)
    sign(receiver, key, lambda why, *_: refused.append(why))
    sign(other, hashlib.sha256(b"another key").digest(), lambda *a: None)
    hb = ml.MAVLink_heartbeat_message(1, 0, 0, 0, 0, 3)
    good = bytes(hb.pack(sender.mav))
    assert [m.get_type() for m in receiver.mav.parse_buffer(good)] == ["HEARTBEAT"]
    unsigned = bytes(hb.pack(ml.MAVLink(None, srcSystem=1, srcComponent=1)))
    forged = bytes(hb.pack(other.mav))
    # a forged packet with a timestamp far ahead must not lock the true sender out
    ahead = bytearray(good)
    ahead[-12:-6] = (2**48 - 1).to_bytes(6, "little")
    for data in (unsigned, forged, bytes(ahead), good):  # good again: a replay
        assert [m.get_type() for m in receiver.mav.parse_buffer(data)] == ["BAD_DATA"]
    assert refused == ["unsigned", "bad signature", "bad signature", "old timestamp"]
    later = bytes(hb.pack(sender.mav))
    assert [m.get_type() for m in receiver.mav.parse_buffer(later)] == ["HEARTBEAT"]
