"""The telemetry intake of ``coopgvf fly``: every received message taken into the state of
its vehicle (or, a theta message, into :mod:`.peers`), the check of each vehicle's firmware,
waiting to hear the vehicles and the freshness of their positions.

:func:`take` is the one place where a received message reaches that state, and every
message passes the gate (:mod:`coopgvf.flight.gate`) first: a message outside its physical
range, a clock that jumps or goes back, is refused whole (counted and reported by the
:class:`~coopgvf.flight.gate.Tally`) and changes nothing, not even the time the vehicle was
last heard.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.flight.fly.events import say
from coopgvf.flight.fly.gcs import take_answer
from coopgvf.flight.fly.peers import PeerBounds, Thetas, take_theta
from coopgvf.flight.fly.vehicle import Vehicle
from coopgvf.flight.gate import Tally, telemetry_fault
from coopgvf.flight.link import ARDUPLANE, LinkError, modes_of
from coopgvf.model.geodesy import LocalFrame

if TYPE_CHECKING:
    from coopgvf.flight.fly.options import FlyOptions


def take(msg, by_sysid, vehicles, thetas: Thetas, events, ml, tally: Tally,
         bounds: PeerBounds) -> Vehicle | None:
    """Take one message in; the vehicle it came from (None: not one of ours, or refused)."""
    kind = msg.get_type()
    if kind == "BAD_DATA":
        return None
    if kind == "DEBUG_FLOAT_ARRAY":
        take_theta(msg, vehicles, thetas, tally, bounds)
        return None
    v = by_sysid.get(msg.get_srcSystem())
    if v is None or msg.get_srcComponent() != 1:
        return None
    fault = telemetry_fault(msg)
    if fault is not None:
        tally.refuse(f"agent {v.agent}", *fault)
        return None
    if kind == "HEARTBEAT":
        if v.modes is None and not v.refused:
            v.modes = modes_of(int(msg.autopilot), int(msg.type))
            why = _mismatch(v, msg)
            if why:
                v.refused = why
                say(events, f"agent {v.agent}: {why}; it is never commanded")
        if v.refused:
            return v
        v.heartbeat = msg
        guided = v.modes.guided
        v.mode = v.modes.name(msg.custom_mode)
        v.armed = bool(msg.base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED)
        if v.mode == guided and v.armed and not v.engaged_once:
            v.engaged_once = True
            say(events, f"agent {v.agent}: armed and {guided}, guidance on")
        elif v.engaged_once and v.mode != guided and not v.fenced and v.waiting != "left":
            v.waiting = "left"
            say(events, f"agent {v.agent}: left {guided} for {v.mode}; no more guidance")
    elif kind == "ATTITUDE":
        v.roll, v.pitch, v.yaw_ned = msg.roll, msg.pitch, msg.yaw
        v.attitude = True
    elif kind == "VFR_HUD":
        v.airspeed = float(msg.airspeed)
        v.throttle = min(max(float(msg.throttle) / 100.0, 0.0), 1.0)
    elif kind in ("COMMAND_ACK", "PARAM_VALUE"):
        take_answer(msg, v, ml, tally)
    elif kind == "GLOBAL_POSITION_INT":
        return _position(msg, v, tally, events)
    return v


def _position(msg, v: Vehicle, tally: Tally, events) -> Vehicle | None:
    """A position through the vehicle's clock: later than the newest (within the jump limit)
    is kept; a repeated or reordered one ignored; a jump or a rewind refused; a reboot named,
    and the vehicle never commanded again (its clock, on which the ticks run, started over)."""
    t_v, now = msg.time_boot_ms / 1000.0, time.monotonic()
    newest = v.clock.newest
    verdict = v.clock.check(t_v, now)
    if verdict == "old":
        tally.ignore(f"agent {v.agent}", "position not newer than the newest")
        return v
    if verdict == "jump":
        tally.refuse(f"agent {v.agent}", "clock jump",
                     f"a position stamped {t_v:.3f} s, {t_v - newest:.3f} s after the newest")
        return None
    if verdict in ("rewind", "reboot"):
        tally.refuse(f"agent {v.agent}", "clock went back",
                     f"a position stamped {t_v:.3f} s, before the newest ({newest:.3f} s)")
        if verdict == "reboot" and not v.refused:
            v.refused = f"rebooted (its clock went back from {newest:.2f} s to {t_v:.2f} s)"
            say(events, f"agent {v.agent}: {v.refused}; no more guidance")
        return None
    v.clock.accept(t_v, now)
    v.raw.append((t_v, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000.0,
                  msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0, now))
    return v


def track_of(frame: LocalFrame, pending: list) -> list:
    """``(t, position, velocity, wall)`` in ``{I}`` of received positions (one vectorised
    conversion for the batch)."""
    if len(pending) == 1:  # the usual case: scalars cost half as much
        t, lat, lon, alt, vn, ve, vd, wall = pending[0]
        return [(t, frame.to_enu(lat, lon, alt), frame.local_to_enu_vector(lat, lon, ve, vn, -vd),
                 wall)]
    a = np.array([r[:7] for r in pending], dtype=float)
    positions = np.asarray(frame.to_enu(a[:, 1], a[:, 2], a[:, 3]), dtype=float).reshape(-1, 3)
    velocities = np.asarray(frame.local_to_enu_vector(a[:, 1], a[:, 2], a[:, 5], a[:, 4],
                                                      -a[:, 6]), dtype=float).reshape(3, -1).T
    return [(r[0], p, u, r[7]) for r, p, u in zip(pending, positions, velocities, strict=True)]


def _mismatch(v: Vehicle, heartbeat) -> str:
    """Why the vehicle of this ``HEARTBEAT`` cannot be guided as agent ``v`` ("" if it can)."""
    what = f"MAV_AUTOPILOT {int(heartbeat.autopilot)}, MAV_TYPE {int(heartbeat.type)}"
    if v.modes is None:
        return (f"its autopilot and type ({what}) are neither ArduPilot's (Plane, Copter, "
                "Rover) nor PX4's")
    if v.kind == "fixed-wing" and v.modes is not ARDUPLANE:
        return (f"a fixed-wing agent needs an ArduPlane (GUIDED attitude targets); the vehicle "
                f"is a {v.modes.firmware} ({what})")
    if v.kind != "fixed-wing" and v.modes is ARDUPLANE:
        return (f"a {v.kind} agent needs a multirotor or a rover (velocity setpoints); the "
                f"vehicle is a fixed-wing ({what})")
    return ""


def wait_heard(conns, o: FlyOptions, by_sysid: dict[int, Vehicle], tally: Tally) -> None:
    deadline = time.monotonic() + o.wait
    while time.monotonic() < deadline:
        for conn in conns:
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1 / len(conns))
            if msg is not None and msg.get_srcSystem() in by_sysid and \
                    msg.get_srcComponent() == 1:
                return
    ids = ", ".join(str(s) for s in sorted(by_sysid))
    refused = tally.counts.get("link", {})
    why = "; ".join(f"{n} packets refused ({k.split(': ', 1)[-1]})" for k, n in
                    sorted(refused.items()))
    raise LinkError(f"no vehicle heard on {', '.join(o.urls)} within {o.wait:g} s (HEARTBEAT "
                    f"from system id {ids}, component 1)" +
                    (f"; {why}: are the vehicles signing with the same --signing-key?"
                     if why else ""))


def check_fresh(vehicles, now: float, o: FlyOptions, events) -> None:
    for v in vehicles.values():
        if v.pos is not None and not v.stale and now - v.last_fresh_wall > o.telemetry_timeout:
            v.stale = True
            say(events, f"agent {v.agent}: no position for {o.telemetry_timeout:g} s; "
                        "not commanded until it is heard again")
