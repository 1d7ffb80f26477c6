"""The aircraft of ``coopgvf sitl``: one JSBSim aircraft flown by the PID inner loops, with
ArduPlane's modes (see :mod:`coopgvf.flight.sitl`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coopgvf.flight.link import ARDUPLANE, roll_pitch
from coopgvf.flight.sitl.telemetry import heartbeat, telemetry, wrap
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot
from coopgvf.model.geodesy import LocalFrame

_BANK_CRUISE = 0.35


class TestVehicle:
    """One JSBSim aircraft with modes, as the link sees it (see :mod:`coopgvf.flight.sitl`)."""

    def __init__(self, sysid: int, plane: JSBSimAircraft, *, guided_timeout: float,
                 armed: bool = True):
        self.sysid, self.plane = sysid, plane
        self.autopilot = Autopilot(plane)
        self.armed = armed
        self.guided_timeout = guided_timeout
        self.roll_cmd = 0.0  # guidance's sign: positive into a counter-clockwise turn
        self.climb_cmd = 0.0
        self.airspeed_cmd = plane.trim_airspeed
        self.last_target = -math.inf
        #: ``(v_min, v_max)``: the airspeeds ``MAV_CMD_DO_CHANGE_SPEED`` may ask for
        self.speed_limits: tuple[float, float] = (0.0, math.inf)
        self.events: list[str] = []
        self.mode = ""
        self.set_mode("CRUISE", "start")

    def _state(self) -> tuple[np.ndarray, float, float]:
        m = self.plane.measure()
        return m.position, math.atan2(m.velocity[1], m.velocity[0]), m.airspeed

    def set_mode(self, mode: str, why: str) -> None:
        pos, chi, _ = self._state()
        self.hold_course, self.hold_alt = chi, float(pos[2])
        if mode != self.mode:
            self.events.append(f"t = {self.plane.t:.2f} s: vehicle {self.sysid} {mode} ({why})")
        self.mode = mode
        if mode == "GUIDED":
            self.last_target = self.plane.t
            self.airspeed_cmd = self.plane.trim_airspeed

    def on_attitude_target(self, q) -> None:
        if self.mode != "GUIDED":
            return
        roll_ned, pitch = roll_pitch(q)
        v = max(self.plane.attitude()[2], 1.0)
        self.roll_cmd, self.climb_cmd = -roll_ned, v * math.sin(pitch)
        self.last_target = self.plane.t

    def inner_commands(self) -> tuple[float, float, float]:
        """``(roll, climb rate, airspeed)`` for the autopilot (guidance's roll sign)."""
        t = self.plane.t
        if self.mode == "GUIDED":
            if t - self.last_target > self.guided_timeout:
                self.set_mode("CRUISE", f"no attitude target for {self.guided_timeout:g} s")
            else:
                return self.roll_cmd, self.climb_cmd, self.airspeed_cmd
        pos, chi, _ = self._state()
        if self.mode == "LOITER":
            roll = _BANK_CRUISE
        else:
            course = self.hold_course
            if self.mode == "RTL":
                course = math.atan2(-pos[1], -pos[0])
            roll = max(-_BANK_CRUISE, min(_BANK_CRUISE, 1.0 * wrap(course - chi)))
        climb = max(-2.0, min(2.0, 0.2 * (self.hold_alt - pos[2])))
        return roll, climb, self.plane.trim_airspeed

    def step(self, roll: float, climb: float, airspeed: float) -> None:
        p = self.plane
        p.controls(*self.autopilot.update(p.attitude(), -roll, climb, airspeed))
        p.step()

    # the interface serve() drives, shared with KinematicVehicle
    modes = ARDUPLANE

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

    def telemetry(self, mav, frame: LocalFrame, hud: bool) -> list[Any]:
        return telemetry(mav, self, frame, hud)

    def heartbeat(self, ml, mav):
        # MAV_AUTOPILOT_ARDUPILOTMEGA, as ArduPlane reports: independent clients (MAVSDK,
        # MAVProxy) read its custom_mode as ArduPlane's modes only then
        return heartbeat(ml, mav, self, ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_ARDUPILOTMEGA)

    def close(self) -> None:
        self.plane.close()
