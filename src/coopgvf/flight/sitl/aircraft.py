"""The aircraft of ``coopgvf sitl``: one JSBSim aircraft with ArduPlane's modes and, by
default, ArduPlane's GUIDED rules (see :mod:`coopgvf.flight.sitl` and docs/mavlink.md's table
of rules); ``ideal=True`` keeps the idealised vehicle of earlier versions (the pitch read as the
flight-path angle, the airspeed held by its own loop, CRUISE after the guided timeout)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coopgvf.flight.link import ARDUPLANE, roll_pitch
from coopgvf.flight.sitl.arduplane import AttitudeHold, EnergyThrottle
from coopgvf.flight.sitl.params import ParamStore
from coopgvf.flight.sitl.telemetry import heartbeat, telemetry, wrap
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot
from coopgvf.model.geodesy import LocalFrame

_BANK_CRUISE = 0.35
#: ``SET_ATTITUDE_TARGET.type_mask`` bits: thrust ignored (6), attitude ignored (7).
_IGNORE_THRUST, _IGNORE_ATTITUDE = 1 << 6, 1 << 7


class TestVehicle:
    """One JSBSim aircraft with modes, as the link sees it (see :mod:`coopgvf.flight.sitl`)."""

    def __init__(self, sysid: int, plane: JSBSimAircraft, *, guided_timeout: float,
                 armed: bool = True, ideal: bool = False):
        self.sysid, self.plane = sysid, plane
        self.autopilot = Autopilot(plane)
        self.throttle = EnergyThrottle(plane.trim_throttle, plane.dt)
        self.hold = AttitudeHold(self.autopilot)
        self.armed, self.ideal = armed, ideal
        self.params = ParamStore("ArduPlane", sysid)
        self.params.set("GUIDED_TIMEOUT", guided_timeout)
        self.roll_cmd = 0.0  # guidance's sign: positive into a counter-clockwise turn
        self.climb_cmd = 0.0  # the idealised vehicle's climb rate
        self.pitch_cmd = plane.trim_pitch  # ArduPlane's: a pitch attitude
        self.thrust_cmd = 0.0
        self.airspeed_cmd = plane.trim_airspeed
        self.last_target = self.last_thrust = -math.inf
        self.last_gcs = 0.0  # vehicle time of the last HEARTBEAT of SYSID_MYGCS (0: none)
        self.h_dem = 0.0
        #: a guided altitude command (``MAV_CMD_GUIDED_CHANGE_ALTITUDE``): TECS's height demand
        #: slews to ``alt_target`` at ``alt_rate`` m/s (0: at once)
        self.alt_target: float | None = None
        self.alt_rate = 0.0
        self.center = np.zeros(2)  # the guided point of the loiter
        self.loitering = False
        #: texts for the ground station (STATUSTEXT), sent and emptied by the server
        self.texts: list[str] = []
        self.events: list[str] = []
        self.mode = ""
        self.set_mode("CRUISE", "start")

    @property
    def guided_timeout(self) -> float:
        return self.params["GUIDED_TIMEOUT"]

    @property
    def speed_limits(self) -> tuple[float, float]:
        """``(AIRSPEED_MIN, AIRSPEED_MAX)``: the airspeeds ``DO_CHANGE_SPEED`` may set."""
        return self.params["AIRSPEED_MIN"], self.params["AIRSPEED_MAX"]

    def _state(self) -> tuple[np.ndarray, float, float]:
        m = self.plane.measure()
        return m.position, math.atan2(m.velocity[1], m.velocity[0]), m.airspeed

    def set_mode(self, mode: str, why: str) -> None:
        pos, chi, _ = self._state()
        self.hold_course, self.hold_alt = chi, float(pos[2])
        if mode != self.mode:
            self.events.append(f"t = {self.plane.t:.2f} s: vehicle {self.sysid} {mode} ({why})")
        self.mode = mode
        if mode == "GUIDED":  # ModeGuided::_enter: the guided point and TECS's demands
            self.last_target = self.last_thrust = -math.inf if not self.ideal else self.plane.t
            self.center = np.array(pos[:2], dtype=float)
            self.loitering = False
            self.h_dem = float(pos[2])
            self.alt_target = None
            self.airspeed_cmd = (self.plane.trim_airspeed if self.ideal
                                 else self.params["AIRSPEED_CRUISE"])

    def on_heartbeat(self, sysid: int) -> None:
        """A HEARTBEAT from ``sysid``: the GCS failsafe's timer if it is ``SYSID_MYGCS``."""
        if sysid == self.params["SYSID_MYGCS"]:
            self.last_gcs = max(self.plane.t, 1e-9)

    def on_attitude_target(self, q, type_mask: int = 71, thrust: float = 0.0) -> None:
        if self.mode != "GUIDED" or type_mask & _IGNORE_ATTITUDE:
            return
        roll_ned, pitch = roll_pitch(q)
        if self.ideal:
            v = max(self.plane.attitude()[2], 1.0)
            self.roll_cmd, self.climb_cmd = -roll_ned, v * math.sin(pitch)
        else:  # ModeGuided::update: clamped to ROLL_LIMIT_DEG and the pitch limits
            p = self.params
            r_max = math.radians(p["ROLL_LIMIT_DEG"])
            self.roll_cmd = -min(max(roll_ned, -r_max), r_max)
            self.pitch_cmd = min(max(pitch, math.radians(p["PTCH_LIM_MIN_DEG"])),
                                 math.radians(p["PTCH_LIM_MAX_DEG"]))
            if not type_mask & _IGNORE_THRUST:
                self.thrust_cmd = min(max(float(thrust), 0.0), 1.0)
                self.last_thrust = self.plane.t
        self.last_target = self.plane.t
        self.loitering = False

    def change_speed(self, speed_type: int, speed: float) -> None:
        """``MAV_CMD_DO_CHANGE_SPEED`` (``Plane::do_change_speed``): an airspeed applied only
        within ``[AIRSPEED_MIN, AIRSPEED_MAX]``, each applied one said in a STATUSTEXT; a
        ground speed said (ArduPlane sets its minimum ground speed, not modelled). Accepted
        in any case (the caller acknowledges it)."""
        if self.ideal:
            if speed > 0 and self.mode == "GUIDED":
                self.airspeed_cmd = float(speed)
            return
        lo, hi = self.speed_limits
        if speed_type == 0 and lo <= speed <= hi:
            self.airspeed_cmd = float(speed)
            self.texts.append(f"Set airspeed {int(speed)} m/s")
        elif speed_type == 1:
            self.texts.append(f"Set groundspeed {int(speed)}")

    def guided_slew(self, command: int, frame: int, z: float, param1: float, param2: float,
                    param3: float) -> str:
        """ArduPlane's guided slew commands (``COMMAND_INT``; ``ArduPlane/GCS_Mavlink.cpp``,
        ``handle_command_int_guided_slew_commands``): the ``MAV_RESULT`` name of the answer.

        ``MAV_CMD_GUIDED_CHANGE_ALTITUDE`` (43001) sets TECS's height demand to ``z`` (m,
        above home in ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` (3), above sea level in
        ``MAV_FRAME_GLOBAL`` (0); home is ``z = 0`` of ``{I}``), reached at ``param3`` m/s (0:
        at once); ``z`` of 0 or -1 and other frames are denied. ``MAV_CMD_GUIDED_CHANGE_SPEED``
        (43000) sets the airspeed demand to ``param2`` (``param1`` 0: airspeed only), denied
        outside ``[AIRSPEED_MIN, AIRSPEED_MAX]``. Both fail outside GUIDED.

        Examples
        --------
        The same rules on a stand-in that holds only what the method reads:

        >>> from types import SimpleNamespace
        >>> tv = SimpleNamespace(mode="GUIDED", h_sl0=100.0, speed_limits=(20.0, 60.0),
        ...                      alt_target=None, alt_rate=0.0, airspeed_cmd=43.0)
        >>> TestVehicle.guided_slew(tv, 43001, 3, 650.0, 0, 0, 2.0), tv.alt_target, tv.alt_rate
        ('ACCEPTED', 650.0, 2.0)
        >>> TestVehicle.guided_slew(tv, 43001, 0, 650.0, 0, 0, 0.0), tv.alt_target
        ('ACCEPTED', 550.0)
        >>> TestVehicle.guided_slew(tv, 43001, 3, 0.0, 0, 0, 0), TestVehicle.guided_slew(
        ...     tv, 43000, 0, 0, 0, 70.0, 0), tv.airspeed_cmd
        ('DENIED', 'DENIED', 43.0)
        """
        if self.mode != "GUIDED":
            return "FAILED"
        if command == 43001:
            if z in (0.0, -1.0) or frame not in (0, 3):
                return "DENIED"
            self.alt_target = float(z) if frame == 3 else float(z) - self.h_sl0
            self.alt_rate = abs(float(param3))
            return "ACCEPTED"
        lo, hi = self.speed_limits
        if int(param1) != 0 or not lo <= param2 <= hi:
            return "DENIED"
        self.airspeed_cmd = float(param2)
        return "ACCEPTED"

    def _slew_height_demand(self) -> None:
        """One step of the height demand towards a guided altitude command's target."""
        if self.alt_target is None:
            return
        gap = self.alt_target - self.h_dem
        step = abs(gap) if self.alt_rate == 0 else min(abs(gap), self.alt_rate * self.plane.dt)
        self.h_dem += math.copysign(step, gap)

    def _loiter_roll(self, pos, chi: float, limit: float) -> float:
        """Roll (guidance's sign) onto a clockwise circle of ``WP_LOITER_RAD`` around the
        guided point (ArduPlane's ``update_loiter``; the circle is flown as tight as the roll
        limit allows)."""
        r = np.asarray(pos[:2], dtype=float) - self.center
        d = max(float(np.hypot(*r)), 1e-6)
        tangent = math.atan2(r[1], r[0]) - math.pi / 2  # clockwise seen from above
        chi_des = tangent - math.atan(0.02 * (d - self.params["WP_LOITER_RAD"]))
        return max(-limit, min(limit, 1.5 * wrap(chi_des - chi)))

    def inner_commands(self) -> tuple:
        """What the inner loops fly now: ``("climb", roll, climb rate, airspeed)`` or
        ``("attitude", roll, pitch, throttle or None)`` (guidance's roll sign)."""
        t = self.plane.t
        p = self.params
        if (not self.ideal and p["FS_GCS_ENABL"] and self.last_gcs > 0
                and t - self.last_gcs > p["FS_LONG_TIMEOUT"] and self.mode not in ("RTL",)):
            self.set_mode("RTL", f"GCS failsafe: no HEARTBEAT from system "
                                 f"{int(p['SYSID_MYGCS'])} for {p['FS_LONG_TIMEOUT']:g} s")
        if self.mode == "GUIDED":
            fresh = t - self.last_target <= self.guided_timeout
            if self.ideal:
                if fresh:
                    return "climb", self.roll_cmd, self.climb_cmd, self.airspeed_cmd
                self.set_mode("CRUISE", f"no attitude target for {self.guided_timeout:g} s")
            elif fresh:
                thrust = None
                if p["TRIM_THROTTLE"] > 1 and t - self.last_thrust <= self.guided_timeout:
                    thrust = self.thrust_cmd
                return "attitude", self.roll_cmd, self.pitch_cmd, thrust
            else:
                pos, chi, _ = self._state()
                if not self.loitering:
                    self.loitering = True
                    why = (f"no attitude target for {self.guided_timeout:g} s"
                           if self.last_target > -math.inf else "no attitude target yet")
                    self.events.append(f"t = {t:.2f} s: vehicle {self.sysid} loiters in GUIDED "
                                       f"({why})")
                roll = self._loiter_roll(pos, chi, math.radians(p["ROLL_LIMIT_DEG"]))
                climb = max(-2.0, min(2.0, 0.2 * (self.h_dem - pos[2])))
                return "climb", roll, climb, self.airspeed_cmd
        pos, chi, _ = self._state()
        if self.mode == "LOITER":
            roll = _BANK_CRUISE
        else:
            course = self.hold_course
            if self.mode == "RTL":
                course = math.atan2(-pos[1], -pos[0])
            roll = max(-_BANK_CRUISE, min(_BANK_CRUISE, 1.0 * wrap(course - chi)))
        climb = max(-2.0, min(2.0, 0.2 * (self.hold_alt - pos[2])))
        return "climb", roll, climb, self.plane.trim_airspeed

    def step(self, kind: str, roll: float, a: float, b) -> None:
        p = self.plane
        self._slew_height_demand()
        state = p.attitude()
        if kind == "climb":
            p.controls(*self.autopilot.update(state, -roll, a, b))
        else:
            aileron, elevator, rudder = self.hold.update(state, -roll, a, self.airspeed_cmd)
            if b is None:
                h = self.hold_alt_now()
                b = self.throttle.update(h, state[6], state[2], self.h_dem, self.airspeed_cmd)
            p.controls(aileron, elevator, rudder, b)
        p.step()

    def hold_alt_now(self) -> float:
        """The height in ``{I}`` (m), from JSBSim's height above sea level."""
        return self.plane["position/h-sl-meters"] - self.h_sl0

    # the interface serve() drives, shared with KinematicVehicle
    modes = ARDUPLANE

    @property
    def h_sl0(self) -> float:
        """JSBSim's sea-level height of ``z = 0`` in ``{I}`` (m), fixed at the first call."""
        if not hasattr(self, "_h_sl0"):
            self._h_sl0 = self.plane["position/h-sl-meters"] - float(
                self.plane.measure().position[2])
        return self._h_sl0

    @property
    def t(self) -> float:
        """Vehicle time, s."""
        return self.plane.t

    @property
    def dt(self) -> float:
        """The physics step, s."""
        return self.plane.dt

    def outer(self) -> None:
        """The outer loops: the inner commands held until the next call."""
        self.held = self.inner_commands()

    def advance(self) -> None:
        """One physics step on the held commands."""
        self.step(*self.held)

    def telemetry(self, mav, frame: LocalFrame, wanted) -> list[Any]:
        return telemetry(mav, self, frame, wanted)

    def heartbeat(self, ml, mav):
        pilot = ml.MAV_AUTOPILOT_GENERIC if self.ideal else ml.MAV_AUTOPILOT_ARDUPILOTMEGA
        return heartbeat(ml, mav, self, ml.MAV_TYPE_FIXED_WING, pilot)

    def close(self) -> None:
        self.plane.close()
