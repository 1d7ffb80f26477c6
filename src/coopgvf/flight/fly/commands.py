"""The commands of ``coopgvf fly``: what a tick's guidance becomes for the vehicle (an
aircraft's attitude target and speed command, a multirotor's or rover's velocity setpoint),
clamped to its limits; the last barrier before a command is sent (:func:`command_fault`);
the safety fence; the requests of the guided mode."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.flight.fly.events import say
from coopgvf.flight.fly.gcs import speed_range
from coopgvf.flight.fly.vehicle import Vehicle
from coopgvf.flight.gate import Tally, finite
from coopgvf.flight.link import quaternion
from coopgvf.model.flight_dynamics.air_data import command_in_wind

if TYPE_CHECKING:
    from coopgvf.flight.fly.options import FlyOptions

#: ``SET_ATTITUDE_TARGET.type_mask``: ignore the body rates (bits 0-2); the attitude and the
#: thrust are used (ArduPlane takes the thrust when its bit is clear and TRIM_THROTTLE > 1).
TYPE_MASK = 0b0000111
#: ``SET_POSITION_TARGET_LOCAL_NED.type_mask`` of a velocity setpoint: position (bits 0-2),
#: acceleration (6-8), yaw (10) and yaw rate (11) ignored (integrators: multirotors).
VELOCITY_MASK = 0b110111000111
#: The same with the yaw rate used (unicycles: rovers).
VELOCITY_YAW_RATE_MASK = 0b010111000111
#: Vehicle seconds between two ``DO_CHANGE_SPEED`` of an aircraft, at least (each is said in
#: a STATUSTEXT by ArduPlane); one is sent only when the airspeed asked changes.
_SPEED_EVERY = 1.0
#: Smallest change of the airspeed asked that is sent, m/s.
_SPEED_STEP = 0.5
#: PX4: wall seconds of streamed setpoints before OFFBOARD is first requested (PX4 wants more
#: than 1 s of them at more than 2 Hz).
_PX4_STREAM_FIRST = 1.5
#: The fixed-wing attitude target: the angle of attack estimate's time constant, s.
_ALPHA_TAU = 1.0


def setpoint(cmd, vehicle, kind: str, heading: float, dim: int) -> tuple[np.ndarray, float | None]:
    """``(velocity in {I}, turn rate)`` of a kinematic agent's command, clamped to its limits:
    an integrator's velocity (its size at most ``v_max``; no turn rate), a unicycle's speed
    (in ``[v_min, v_max]``) along its heading and its turn rate (at most ``turn_rate_max``)."""
    u = np.zeros(3)
    if kind == "integrator":
        u[:dim] = cmd.velocity
        size = float(np.linalg.norm(u))
        v_max = vehicle.v_max if vehicle.v_max is not None else math.inf
        if size > v_max:
            u *= v_max / size
        return u, None
    v_max = vehicle.v_max if vehicle.v_max is not None else math.inf
    speed = min(max(cmd.speed, vehicle.v_min), v_max)
    w_max = vehicle.turn_rate_max if vehicle.turn_rate_max is not None else math.inf
    u[0], u[1] = speed * math.cos(heading), speed * math.sin(heading)
    return u, min(max(cmd.turn_rate, -w_max), w_max)


def send_velocity(conn, ml, v: Vehicle, frame, t: float, velocity, turn_rate) -> None:
    """``SET_POSITION_TARGET_LOCAL_NED`` of a velocity in ``{I}`` (ENU at the origin): turned
    into the NED axes at the vehicle, the turn rate (counter-clockwise, about up) into a yaw
    rate (clockwise, about down). A rover's (a turn rate given) goes in ``MAV_FRAME_BODY_NED``
    as ``vx`` = its speed along its heading: ArduRover takes the direction from the sign of
    ``vx`` in every frame, so a southward LOCAL_NED velocity would drive it in reverse."""
    mask = VELOCITY_MASK if turn_rate is None else VELOCITY_YAW_RATE_MASK
    if turn_rate is not None:
        speed = math.hypot(float(velocity[0]), float(velocity[1]))
        conn.mav.set_position_target_local_ned_send(
            round(t * 1000) % 2**32, v.sysid, 1, ml.MAV_FRAME_BODY_NED, mask, 0.0, 0.0, 0.0,
            speed, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -float(turn_rate))
        return
    lat, lon = v.geo
    e, n, u = frame.enu_to_local_vector(lat, lon, velocity)
    conn.mav.set_position_target_local_ned_send(
        round(t * 1000) % 2**32, v.sysid, 1, ml.MAV_FRAME_LOCAL_NED, mask, 0.0, 0.0, 0.0,
        float(n), float(e), float(-u), 0.0, 0.0, 0.0, 0.0, 0.0)


def pitch_and_thrust(v: Vehicle, t: float, air: float, climb: float) -> tuple[float, float]:
    """The pitch attitude (rad) and thrust (0-1) of an aircraft's attitude target.

    ArduPlane holds the target's pitch as a pitch attitude, so the pitch sent is the
    flight-path angle asked, ``asin(climb / air)``, plus the angle of attack the aircraft
    flies, estimated from its telemetry as ``pitch - asin(hdot / V)`` through a first-order
    filter of :data:`_ALPHA_TAU` (it absorbs the bank's and the speed's effect, and any bias,
    as an integral of the climb-rate error would). The thrust is coopgvf's own airspeed loop,
    the inner loop's (:class:`~coopgvf.model.flight_dynamics.autopilot.AutopilotGains`:
    ``speed_kp``, ``speed_ki``, ``climb_throttle``) from the throttle the vehicle reported
    (VFR_HUD) at the first command; with the thrust given, ArduPlane's TECS no longer fights
    the climbs toward the height of the GUIDED entry."""
    from coopgvf.model.flight_dynamics.autopilot import AutopilotGains

    g = AutopilotGains()
    v_air = max(float(v.airspeed or air), 1.0)
    hdot = float(v.pos[2][2])
    if v.last_cmd_t is None:  # the loop's integral starts at the throttle reported
        v.thrust_i = 0.5 if v.throttle is None else v.throttle
    dt = 0.0 if v.last_cmd_t is None else min(max(t - v.last_cmd_t, 0.0), 1.0)
    v.last_cmd_t = t
    alpha_now = v.pitch - math.asin(min(max(hdot / v_air, -0.9), 0.9))
    if v.alpha is None:
        v.alpha = alpha_now
    else:
        v.alpha += (alpha_now - v.alpha) * min(1.0, dt / _ALPHA_TAU)
    gamma = math.asin(min(max(climb / max(air, 1.0), -0.5), 0.5))
    pitch = min(max(gamma + v.alpha, -_PITCH_MAX), _PITCH_MAX)
    e = air - v_air
    thrust = g.speed_kp * e + g.climb_throttle * climb + v.thrust_i
    if 0.0 < thrust < 1.0:
        v.thrust_i += g.speed_ki * e * dt
    return pitch, min(max(thrust, 0.0), 1.0)


def air_command(cmd, vehicle, chi: float, heading: float, vel, w) -> tuple[float, float, float]:
    """``(airspeed, roll, climb rate)`` of a command through the wind triangle, clamped to the
    vehicle's limits (roll positive into a counter-clockwise turn)."""
    c_max = vehicle.climb_rate_max if vehicle.climb_rate_max is not None else math.inf
    climb = min(max(cmd.climb_rate, -c_max), c_max)
    v_hi = vehicle.v_max if vehicle.v_max is not None else math.inf
    air, roll = command_in_wind(cmd.speed, climb, cmd.turn_rate, chi, heading, vel, w,
                                v_min=vehicle.v_min, v_max=v_hi, bank_max=vehicle.bank_max,
                                gravity=vehicle.gravity)
    return air, roll, climb


#: Slack of the barrier's comparisons with the clamps (relative).
_SLACK = 1e-9
#: Largest pitch attitude sent, rad (the flight-path angle and the angle of attack).
_PITCH_MAX = math.radians(25.0)


def _bound(value: float | None) -> float:
    return math.inf if value is None else float(value)


def command_fault(vehicle, kind: str, out, yaw: float) -> str:
    """Why the command ``out`` of a tick must not leave ("": it may): every field finite and
    inside the vehicle's clamps. An aircraft's ``(airspeed, roll, climb rate)``: the airspeed
    in ``[v_min, v_max]``, ``|roll|`` at most ``bank_max``, ``|climb|`` at most
    ``climb_rate_max``, the yaw finite; a multirotor's velocity at most ``v_max`` in size; a
    rover's speed in ``[v_min, v_max]`` and turn rate at most ``turn_rate_max``."""
    if kind == "fixed-wing":
        air, roll, climb = out
        if not finite(air, roll, climb, yaw):
            return f"airspeed {air!r}, roll {roll!r}, climb {climb!r}, yaw {yaw!r} not finite"
        lo, hi = float(vehicle.v_min), _bound(vehicle.v_max)
        checks = [("airspeed", air, lo, hi), ("roll", abs(roll), 0.0, _bound(vehicle.bank_max)),
                  ("climb rate", abs(climb), 0.0, _bound(vehicle.climb_rate_max))]
    else:
        velocity, rate = out
        values = [*(float(c) for c in velocity), 0.0 if rate is None else rate]
        if not finite(*values):
            return f"velocity {list(velocity)!r}, turn rate {rate!r} not finite"
        size = math.sqrt(sum(c * c for c in values[:3]))
        checks = [("speed", size, 0.0, _bound(vehicle.v_max))]
        if rate is not None:
            checks = [("speed", size, float(vehicle.v_min), _bound(vehicle.v_max)),
                      ("turn rate", abs(rate), 0.0, _bound(vehicle.turn_rate_max))]
    for name, value, lo, hi in checks:
        slack = _SLACK * max(1.0, abs(lo), abs(hi) if math.isfinite(hi) else 1.0)
        if not lo - slack <= value <= hi + slack:
            return f"{name} {value:g} outside [{lo:g}, {hi:g}]"
    return ""


def command(ml, v: Vehicle, t: float, out, safety, o: FlyOptions, events, frame, latencies,
            tick_wall: float, vehicle, tally: Tally) -> None:
    """Command ``v`` after its tick at ``t`` (``out``: the ``(airspeed, roll, climb rate)`` of an
    aircraft, the ``(velocity, turn rate)`` of a kinematic vehicle) if it is armed, in its guided
    mode, fresh and inside the safety limits; else request a mode or say what it waits for.
    A command that fails :func:`command_fault` (``vehicle``: the agent's model, its clamps) is
    withheld: nothing is sent for this tick, and ``tally`` counts it.
    The time from ``tick_wall`` to the send goes into ``latencies``."""
    conn = v.conn
    if safety is not None and not v.fenced:
        why = safety.breach(v.pos[1])
        if why:
            v.fenced = True
            mode = v.modes.rtl if safety.action == "rtl" else v.modes.loiter
            conn.mav.command_long_send(v.sysid, 1, ml.MAV_CMD_DO_SET_MODE, 0,
                                       ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                       *v.modes.request(mode), 0, 0, 0, 0)
            say(events, f"agent {v.agent}: {why} at t = {t:.2f} s; {mode} requested, no more "
                        "guidance")
    ready = v.armed and v.mode == v.modes.guided and not v.stale and not v.fenced
    if not ready:
        _engage_or_wait(conn, ml, v, o, events, frame, t)
        return
    why = command_fault(vehicle, v.kind, out, v.yaw_ned)
    if why:
        tally.refuse(f"agent {v.agent}", "command outside the clamps",
                     f"the command of t = {t:.2f} s: {why}", what="withheld")
        return
    if v.kind == "fixed-wing":
        air, roll, climb = out
        lo, hi = speed_range(v, vehicle)  # within the airspeeds the vehicle applies
        air = min(max(air, lo), hi)
        pitch, thrust = pitch_and_thrust(v, t, air, climb)
        q = quaternion(-roll, pitch, v.yaw_ned)
        if not (finite(*q, thrust) and abs(pitch) <= _PITCH_MAX + _SLACK
                and 0.0 <= thrust <= 1.0):
            tally.refuse(f"agent {v.agent}", "command outside the clamps",
                         f"the command of t = {t:.2f} s: attitude {q!r}, thrust {thrust!r}",
                         what="withheld")
            return
        conn.mav.set_attitude_target_send(round(t * 1000) % 2**32, v.sysid, 1, TYPE_MASK,
                                          q, 0.0, 0.0, 0.0, thrust)
        asked = min(max(round(air / _SPEED_STEP) * _SPEED_STEP, lo), hi)
        if asked != v.speed_sent and t - v.last_speed_cmd >= _SPEED_EVERY - 1e-9:
            conn.mav.command_long_send(v.sysid, 1, ml.MAV_CMD_DO_CHANGE_SPEED, 0, 0, asked,
                                       -1, 0, 0, 0, 0)
            v.last_speed_cmd, v.speed_sent = t, asked
    else:
        send_velocity(conn, ml, v, frame, t, *out)
    done = time.monotonic()
    latencies.append(done - tick_wall)
    v.commands += 1
    v.last_command_wall = done


def _engage_or_wait(conn, ml, v: Vehicle, o: FlyOptions, events, frame, t: float) -> None:
    if v.fenced or v.stale or v.waiting == "left":
        return
    guided = v.modes.guided
    if not v.armed:
        why = "to be armed (fly never arms a vehicle)"
    elif o.engage and not v.engaged_once:
        now = time.monotonic()
        stream_ok = True
        if v.modes.px4:  # PX4 takes OFFBOARD only while setpoints stream (> 2 Hz): hold still
            send_velocity(conn, ml, v, frame, t, np.zeros(3),
                          0.0 if v.kind == "unicycle" else None)
            if v.stream_since is None:
                v.stream_since = now
            stream_ok = now - v.stream_since >= _PX4_STREAM_FIRST
        if stream_ok and now - v.last_request >= 1.0:
            conn.mav.command_long_send(v.sysid, 1, ml.MAV_CMD_DO_SET_MODE, 0,
                                       ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                       *v.modes.request(guided), 0, 0, 0, 0)
            v.last_request = now
        why = (f"for {guided} (requested, zero-velocity setpoints streaming)" if v.modes.px4
               else f"for {guided} (requested)")
    else:
        why = f"for {guided} (it is in {v.mode}; --engage requests it)"
    if why != v.waiting:
        v.waiting = why
        say(events, f"agent {v.agent}: waiting {why}")
