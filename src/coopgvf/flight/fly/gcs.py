"""What ``coopgvf fly`` does as a ground station or companion computer, beside the guidance:
a ``HEARTBEAT`` on every link once a second (an ArduPilot's GCS failsafe counts the
heartbeats of ``SYSID_MYGCS``, 255 by default, ``fly``'s system id), the telemetry rates it
needs asked of each vehicle (``MAV_CMD_SET_MESSAGE_INTERVAL``: behind MAVProxy an autopilot
streams at 4 Hz), and an ArduPlane's airspeed limits read (``PARAM_REQUEST_READ`` of
``AIRSPEED_MIN`` and ``AIRSPEED_MAX``), so that the speed commands stay within what the
aircraft applies. Requests are repeated once a second until answered (at most
:data:`TRIES` times); a ``PARAM_VALUE`` passes the gate's check (finite, within
``[0, MAX_SPEED]``) before it is taken."""

from __future__ import annotations

import math

from coopgvf.flight.fly.events import say
from coopgvf.flight.fly.vehicle import Vehicle
from coopgvf.flight.gate import MAX_SPEED, Tally

#: The ArduPlane parameters ``fly`` reads.
AIRSPEED_PARAMS = ("AIRSPEED_MIN", "AIRSPEED_MAX")
#: Requests of the rates and the parameters, at most, per vehicle.
TRIES = 10
#: Rate of the airspeed (VFR_HUD) asked of an aircraft, Hz.
HUD_RATE = 10.0


def heartbeat(conns, ml) -> None:
    """One ``HEARTBEAT`` of a ground station on each link."""
    for c in conns:
        c.mav.heartbeat_send(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0,
                             ml.MAV_STATE_ACTIVE)


def intervals(v: Vehicle, rate: float) -> dict[int, float]:
    """The message id -> interval (µs) ``fly`` asks of vehicle ``v``: its positions and
    attitudes at the control rate, an aircraft's airspeed at :data:`HUD_RATE`."""
    out = {33: 1e6 / rate, 30: 1e6 / rate}
    if v.kind == "fixed-wing":
        out[74] = 1e6 / min(HUD_RATE, rate)
    return out


def set_up(v: Vehicle, ml, rate: float, now: float, events) -> None:
    """Ask vehicle ``v`` (heard, its firmware known) for its rates and parameters, once a
    second until answered."""
    if v.modes is None or v.refused or v.conn is None or now - v.last_setup < 1.0:
        return
    want_rates = v.interval_acks < len(intervals(v, rate))
    want_params = v.kind == "fixed-wing" and not all(p in v.params for p in AIRSPEED_PARAMS)
    if not (want_rates or want_params):
        return
    if v.setup_tries >= TRIES:
        if not v.setup_given_up:
            v.setup_given_up = True
            missing = (["message intervals"] if want_rates else []) + (
                [p for p in AIRSPEED_PARAMS if p not in v.params] if want_params else [])
            say(events, f"agent {v.agent}: no answer to {TRIES} requests of "
                        f"{', '.join(missing)}; flying on what it sends")
        return
    v.setup_tries += 1
    v.last_setup = now
    mav = v.conn.mav
    if want_rates:
        v.interval_acks = 0
        for msg_id, us in intervals(v, rate).items():
            mav.command_long_send(v.sysid, 1, ml.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                  round(us), 0, 0, 0, 0, 0)
    if want_params:
        for name in AIRSPEED_PARAMS:
            if name not in v.params:
                mav.param_request_read_send(v.sysid, 1, name.encode(), -1)


def take_answer(msg, v: Vehicle, ml, tally: Tally) -> None:
    """A ``COMMAND_ACK`` of a ``SET_MESSAGE_INTERVAL`` or a ``PARAM_VALUE`` of ``v``."""
    if msg.get_type() == "COMMAND_ACK":
        if msg.command == ml.MAV_CMD_SET_MESSAGE_INTERVAL and \
                msg.result == ml.MAV_RESULT_ACCEPTED:
            v.interval_acks += 1
        return
    name = msg.param_id
    if isinstance(name, bytes):
        name = name.decode("ascii", "replace")
    name = str(name).split("\x00", 1)[0]
    if name not in AIRSPEED_PARAMS:
        return
    value = float(msg.param_value)
    if not (math.isfinite(value) and 0.0 <= value <= MAX_SPEED):
        tally.refuse(f"agent {v.agent}", "PARAM_VALUE out of range",
                     f"{name} = {value!r} (finite, in [0, {MAX_SPEED:g}] m/s expected)")
        return
    v.params[name] = value


def speed_range(v: Vehicle, model) -> tuple[float, float]:
    """The airspeeds a command may ask of ``v``: the agent's ``[v_min, v_max]`` within the
    vehicle's ``[AIRSPEED_MIN, AIRSPEED_MAX]`` once they are read (the agent's alone if the two
    do not overlap)."""
    lo = float(model.v_min)
    hi = math.inf if model.v_max is None else float(model.v_max)
    a_lo, a_hi = v.params.get("AIRSPEED_MIN", -math.inf), v.params.get("AIRSPEED_MAX", math.inf)
    if max(lo, a_lo) <= min(hi, a_hi):
        return max(lo, a_lo), min(hi, a_hi)
    return lo, hi
