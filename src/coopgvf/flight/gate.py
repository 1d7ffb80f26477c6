"""The gate of everything ``coopgvf fly`` and ``coopgvf sitl`` receive over MAVLink.

Whatever arrives on a link is hostile until checked: a broken sensor, a vehicle that reboots,
anyone who can reach the radio. Every message goes through this module before it may change
any state (a vehicle's position, its clock, the wind estimate, a neighbour's theta, a test
vehicle's commands); a message that fails is dropped whole, counted per source and reason
(:class:`Tally`) and reported at most once per reason every :data:`REPORT_EVERY` seconds.

The physical ranges (documented in docs/mavlink.md, "The gate"):

- positions (``GLOBAL_POSITION_INT``): latitude in [-90, 90] degrees, longitude in
  [-180, 180], altitude in :data:`ALTITUDE` (m above the WGS84 ellipsoid), the heading
  0-35999 centidegrees or 65535 (unknown); the velocities are int16 cm/s, so within
  327.67 m/s by their type;
- attitudes (``ATTITUDE``): finite, roll and yaw in [-2 pi, 2 pi], pitch in [-pi/2, pi/2],
  body rates at most :data:`MAX_BODY_RATE`;
- ``VFR_HUD``: airspeed and ground speed finite, in [0, :data:`MAX_SPEED`]; altitude in
  :data:`ALTITUDE`; climb rate at most :data:`MAX_SPEED` in size;
- every vehicle's clock (``time_boot_ms`` of its positions, :class:`VehicleClock`):
  monotonic, with a jump limit and a named reboot.

The commands a test vehicle receives are checked by :func:`command_fault`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

__all__ = ["ALTITUDE", "JUMP_S", "MAX_BODY_RATE", "MAX_SPEED", "MAX_SPEEDUP", "REBOOT_AFTER",
           "REPORT_EVERY", "REWIND_S", "Tally", "VehicleClock", "command_fault", "finite",
           "telemetry_fault"]

#: Altitudes accepted, m above the WGS84 ellipsoid: the Dead Sea shore (-430 m) less the
#: lowest geoid undulation (-106 m) and a margin, up to 30 km.
ALTITUDE = (-1000.0, 30000.0)
#: Largest airspeed or ground speed accepted, m/s (Mach 1 at sea level is 340 m/s).
MAX_SPEED = 350.0
#: Largest body rate accepted, rad/s.
MAX_BODY_RATE = 50.0
#: A vehicle's clock may run ahead of the newest accepted position by at most
#: ``JUMP_S + MAX_SPEEDUP * (wall seconds since it)``.
JUMP_S = 10.0
#: The fastest simulation a vehicle's clock may be (vehicle seconds per wall second).
MAX_SPEEDUP = 100.0
#: A position more than this older than the newest accepted is a rewind (less: a packet
#: out of order or repeated, ignored).
REWIND_S = 1.0
#: Consecutive rewound positions, each later than the one before, that name a reboot.
REBOOT_AFTER = 5
#: Wall seconds between two reports of one reason from one source.
REPORT_EVERY = 5.0

_TWO_PI = 2 * math.pi


def finite(*values: float) -> bool:
    """Whether every value is a finite number."""
    try:
        return all(math.isfinite(float(x)) for x in values)
    except (TypeError, ValueError):
        return False


def _range(kind: str, name: str, value: float, lo: float, hi: float) -> tuple[str, str] | None:
    """``(reason, detail)`` if ``value`` is not finite or not in ``[lo, hi]``."""
    if not finite(value):
        return f"{kind}.{name} not finite", f"{kind}.{name} = {value!r}"
    if not lo <= float(value) <= hi:
        return (f"{kind}.{name} out of range",
                f"{kind}.{name} = {float(value):g} outside [{lo:g}, {hi:g}]")
    return None


def telemetry_fault(msg) -> tuple[str, str] | None:
    """``(reason, detail)`` of a telemetry message outside its physical range, or None.

    ``reason`` is one of a fixed set (message type, field, "not finite" or "out of range"),
    fit to count by; ``detail`` holds the value received.
    """
    kind = msg.get_type()
    checks: list[tuple[str, float, float, float]] = []
    if kind == "GLOBAL_POSITION_INT":
        checks = [("lat", msg.lat * 1e-7, -90.0, 90.0), ("lon", msg.lon * 1e-7, -180.0, 180.0),
                  ("alt", msg.alt / 1000.0, *ALTITUDE)]
        if msg.hdg != 65535:
            checks.append(("hdg", msg.hdg, 0, 35999))
    elif kind == "ATTITUDE":
        checks = [("roll", msg.roll, -_TWO_PI, _TWO_PI),
                  ("pitch", msg.pitch, -math.pi / 2 - 1e-6, math.pi / 2 + 1e-6),
                  ("yaw", msg.yaw, -_TWO_PI, _TWO_PI)]
        checks += [(k, getattr(msg, k), -MAX_BODY_RATE, MAX_BODY_RATE)
                   for k in ("rollspeed", "pitchspeed", "yawspeed")]
    elif kind == "VFR_HUD":
        checks = [("airspeed", msg.airspeed, 0.0, MAX_SPEED),
                  ("groundspeed", msg.groundspeed, 0.0, MAX_SPEED),
                  ("alt", msg.alt, *ALTITUDE), ("climb", msg.climb, -MAX_SPEED, MAX_SPEED)]
    for name, value, lo, hi in checks:
        fault = _range(kind, name, value, lo, hi)
        if fault is not None:
            return fault
    return None


class VehicleClock:
    """One vehicle's clock, from the ``time_boot_ms`` of its positions.

    :meth:`check` says what a new position's time is: ``"ok"`` (later than the newest
    accepted, within the jump limit), ``"old"`` (not later, by at most :data:`REWIND_S`: a
    packet out of order or repeated, ignored), ``"jump"`` (beyond the jump limit),
    ``"rewind"`` (more than :data:`REWIND_S` before the newest) or ``"reboot"`` (the
    :data:`REBOOT_AFTER`-th rewound position in a row, each later than the one before: the
    vehicle's clock started again). Only :meth:`accept` moves the clock.
    """

    def __init__(self) -> None:
        self.newest: float | None = None
        self.newest_wall = 0.0
        self.rewound: list[float] = []

    def check(self, t: float, wall: float) -> str:
        """The verdict on a position stamped ``t`` (vehicle s) received at ``wall`` (s)."""
        if self.newest is None:
            return "ok"
        if t > self.newest:
            if t - self.newest > JUMP_S + MAX_SPEEDUP * max(wall - self.newest_wall, 0.0):
                return "jump"
            return "ok"
        if t >= self.newest - REWIND_S:
            return "old"
        if self.rewound and t <= self.rewound[-1]:
            self.rewound = []
        self.rewound.append(t)
        del self.rewound[:-REBOOT_AFTER]
        return "reboot" if len(self.rewound) >= REBOOT_AFTER else "rewind"

    def accept(self, t: float, wall: float) -> None:
        """Take ``t`` as the newest position's time."""
        self.newest, self.newest_wall = t, wall
        self.rewound = []


class Tally:
    """Messages refused (and commands withheld), counted per source and reason, each reason
    of a source reported at most once every :data:`REPORT_EVERY` wall seconds.

    Parameters
    ----------
    report
        Called with the text of each report (e.g. printed and recorded).
    every
        Seconds between two reports of one ``(source, reason)``.
    """

    def __init__(self, report: Callable[[str], None], every: float = REPORT_EVERY):
        self.report, self.every = report, float(every)
        self.counts: dict[str, dict[str, int]] = {}
        self.ignored: dict[str, dict[str, int]] = {}
        self._last: dict[tuple[str, str], float] = {}

    def _count(self, table, source: str, reason: str) -> int:
        per = table.setdefault(source, {})
        per[reason] = per.get(reason, 0) + 1
        return per[reason]

    def refuse(self, source: str, reason: str, detail: str, what: str = "refused") -> None:
        """Count a refused message of ``source`` (e.g. ``"agent 2"``) and report it if due."""
        n = self._count(self.counts, source, f"{what}: {reason}")
        now = time.monotonic()
        key = (source, reason)
        if now - self._last.get(key, -math.inf) >= self.every:
            self._last[key] = now
            self.report(f"{source}: {what} {detail} ({reason}; {n} so far)")

    def ignore(self, source: str, reason: str) -> None:
        """Count a message that is valid but not for us (not reported, not a fault)."""
        self._count(self.ignored, source, reason)

    @property
    def total(self) -> int:
        """Messages refused and commands withheld, in all."""
        return sum(n for per in self.counts.values() for n in per.values())

    def as_dict(self) -> dict[str, Any]:
        """The counts, for summary.json (bounded: sources and reasons are fixed sets)."""
        return {"refused": {k: dict(v) for k, v in sorted(self.counts.items())},
                "ignored": {k: dict(v) for k, v in sorted(self.ignored.items())},
                "total": self.total}


def _integer(x: float, lo: int, hi: int) -> bool:
    return finite(x) and float(x) == int(x) and lo <= int(x) <= hi


def command_fault(msg, ml, speed_limits: tuple[float, float] | None) -> str:
    """Why a command to a test vehicle is refused ("" if it is well formed and in range).

    ``COMMAND_LONG``: ``MAV_CMD_DO_SET_MODE`` needs ``param1`` (the mode flags), ``param2``
    and ``param3`` (the modes) integers in 0-255; ``MAV_CMD_COMPONENT_ARM_DISARM`` ``param1``
    exactly 0 or 1; ``MAV_CMD_DO_CHANGE_SPEED`` a speed type (``param1``) 0 or 1, a speed
    (``param2``) within ``speed_limits`` (the aircraft's ``[v_min, v_max]``; None: none may
    be changed) and a throttle (``param3``) of -1 (unchanged) or 0-100. The parameters a
    command does not use are not read. ``SET_ATTITUDE_TARGET``: a finite quaternion of norm
    within 1 % of 1. ``SET_POSITION_TARGET_LOCAL_NED``: finite velocities, each at most
    :data:`MAX_SPEED`, and a finite yaw rate. ``COMMAND_INT`` ``MAV_CMD_GUIDED_CHANGE_SPEED``
    and ``_ALTITUDE``: finite parameters, a height ``z`` within 100 km, a rate ``param3``
    within 1,000.
    """
    kind = msg.get_type()
    if kind == "COMMAND_LONG":
        p1, p2, p3 = msg.param1, msg.param2, msg.param3
        if msg.command == ml.MAV_CMD_DO_SET_MODE:
            if not all(_integer(p, 0, 255) for p in (p1, p2, p3)):
                return (f"DO_SET_MODE with param1-3 = {p1!r}, {p2!r}, {p3!r} (integers 0-255 "
                        "expected)")
        elif msg.command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
            if not finite(p1) or float(p1) not in (0.0, 1.0):
                return f"ARM_DISARM with param1 = {p1!r} (0 or 1 expected)"
        elif msg.command == ml.MAV_CMD_DO_CHANGE_SPEED:
            if speed_limits is None:
                return "DO_CHANGE_SPEED to a vehicle without an airspeed loop"
            lo, hi = speed_limits
            if not _integer(p1, 0, 1):
                return f"DO_CHANGE_SPEED with speed type {p1!r} (0 or 1 expected)"
            if not (finite(p2) and lo <= float(p2) <= hi):
                return f"DO_CHANGE_SPEED to {p2!r} m/s, outside [{lo:g}, {hi:g}] m/s"
            if not (finite(p3) and (float(p3) == -1.0 or 0.0 <= float(p3) <= 100.0)):
                return f"DO_CHANGE_SPEED with throttle {p3!r} (-1 or 0-100 expected)"
        return ""
    if kind == "COMMAND_INT":
        if msg.command in (43000, 43001):  # ArduPilot's GUIDED_CHANGE_SPEED, _ALTITUDE
            values = (msg.param1, msg.param2, msg.param3, msg.z)
            if not finite(*values) or abs(float(msg.z)) > 1e5 or abs(float(msg.param3)) > 1e3:
                return (f"COMMAND_INT {msg.command} with param1-3, z = {values!r} (finite, |z| "
                        "at most 1e5 m, |param3| at most 1e3 expected)")
        return ""
    if kind == "SET_ATTITUDE_TARGET":
        q = list(msg.q)
        if not finite(*q) or abs(math.sqrt(sum(c * c for c in q)) - 1.0) > 0.01:
            return f"SET_ATTITUDE_TARGET with quaternion {q!r} (finite, unit norm expected)"
        return ""
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        v = (msg.vx, msg.vy, msg.vz)
        if not finite(*v) or max(abs(float(c)) for c in v) > MAX_SPEED or not finite(
                msg.yaw_rate):
            return (f"SET_POSITION_TARGET_LOCAL_NED with velocity {v!r}, yaw rate "
                    f"{msg.yaw_rate!r} (finite, at most {MAX_SPEED:g} m/s expected)")
    return ""
