"""fly's fixed-wing command against ArduPlane's rules, without a link: the pitch attitude
(flight-path angle + the measured angle of attack), the thrust of its own airspeed loop, the
airspeed limits read from the vehicle (and the gate on them), the rates asked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.flight.fly.commands import pitch_and_thrust
from coopgvf.flight.fly.gcs import intervals, speed_range, take_answer
from coopgvf.flight.fly.vehicle import Vehicle
from coopgvf.flight.gate import Tally
from coopgvf.flight.link import mavutil
from coopgvf.model.vehicles import FixedWingModel

ml = mavutil().mavlink


def _aircraft(pitch: float, hdot: float, airspeed: float, throttle: float = 0.6) -> Vehicle:
    v = Vehicle(1, None, None, 1, "fixed-wing")
    v.pitch, v.airspeed, v.throttle = pitch, airspeed, throttle
    v.pos = (0.0, np.zeros(3), np.array([40.0, 0.0, hdot]), 0.0)
    return v


@settings(max_examples=60, deadline=None)
@given(alpha=st.floats(-0.05, 0.12), gamma=st.floats(-0.1, 0.1),
       climb=st.floats(-3.0, 3.0), air=st.floats(30.0, 55.0))
def test_the_pitch_sent_is_the_flight_path_angle_plus_the_measured_angle_of_attack(
        alpha, gamma, climb, air):
    v = _aircraft(gamma + alpha, air * math.sin(gamma), air)
    for k in range(60):  # the estimate settles on the angle the aircraft flies
        pitch, thrust = pitch_and_thrust(v, 0.02 * k, air, climb)
        assert 0.0 <= thrust <= 1.0
    assert v.alpha == pytest.approx(alpha, abs=1e-9)
    assert pitch == pytest.approx(math.asin(climb / air) + alpha, abs=1e-9)


def test_the_thrust_holds_the_airspeed():
    """Slower than asked: more thrust, growing with the integral; faster: less."""
    slow = _aircraft(0.03, 0.0, 42.5, throttle=0.6)
    fast = _aircraft(0.03, 0.0, 43.5, throttle=0.6)
    first = [pitch_and_thrust(v, 0.0, 43.0, 0.0)[1] for v in (slow, fast)]
    for t in (1.0, 2.0):
        later = [pitch_and_thrust(v, t, 43.0, 0.0)[1] for v in (slow, fast)]
    assert first[1] < 0.6 < first[0] and later[0] > first[0] and later[1] < first[1]
    climbing = _aircraft(0.03, 0.0, 43.0, throttle=0.6)
    assert pitch_and_thrust(climbing, 0.0, 43.0, 2.0)[1] > 0.6  # the climb's power first


def test_speed_commands_stay_within_the_airspeeds_read_from_the_vehicle():
    model = FixedWingModel(v_min=30.0, v_max=55.0)
    v = _aircraft(0.0, 0.0, 43.0)
    assert speed_range(v, model) == (30.0, 55.0)  # nothing read yet: the agent's
    tally = Tally(lambda text: None)
    for name, value in (("AIRSPEED_MIN", 35.0), ("AIRSPEED_MAX", 48.0),
                        ("AIRSPEED_MAX", math.nan), ("AIRSPEED_MIN", 1e9)):
        take_answer(ml.MAVLink_param_value_message(name.encode(), value, 9, 12, 0), v, ml,
                    tally)
    assert v.params == {"AIRSPEED_MIN": 35.0, "AIRSPEED_MAX": 48.0}
    assert tally.total == 2  # NaN and 1e9 refused by the gate
    assert speed_range(v, model) == (35.0, 48.0)
    v.params = {"AIRSPEED_MIN": 9.0, "AIRSPEED_MAX": 22.0}  # a small UAV's: no overlap
    assert speed_range(v, model) == (30.0, 55.0)


def test_the_rates_asked_and_their_acknowledgements():
    v = _aircraft(0.0, 0.0, 43.0)
    assert intervals(v, 50.0) == {33: 20000.0, 30: 20000.0, 74: 100000.0}
    rover = Vehicle(2, None, None, 2, "unicycle")
    assert 74 not in intervals(rover, 20.0)
    tally = Tally(lambda text: None)
    for result in (ml.MAV_RESULT_ACCEPTED, ml.MAV_RESULT_DENIED, ml.MAV_RESULT_ACCEPTED):
        take_answer(ml.MAVLink_command_ack_message(ml.MAV_CMD_SET_MESSAGE_INTERVAL, result),
                    v, ml, tally)
    assert v.interval_acks == 2
