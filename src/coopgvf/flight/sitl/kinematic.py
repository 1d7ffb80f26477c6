"""The kinematic test vehicles of ``coopgvf sitl``: an ``integrator`` agent as a multirotor, a
``unicycle`` agent as a rover, with ArduPilot's or PX4's modes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coopgvf.flight.sitl.telemetry import heartbeat, wrap
from coopgvf.model.geodesy import LocalFrame

#: ``SET_POSITION_TARGET_LOCAL_NED.type_mask`` bits: velocity ignored, yaw rate ignored.
_IGNORE_VELOCITY, _IGNORE_YAW_RATE = 0b111000, 1 << 11
#: Speed of a kinematic test vehicle's RTL, at most, m/s.
_RTL_SPEED = 2.0
#: PX4's OFFBOARD acceptance: setpoints more often than every ``PX4_STREAM_WINDOW`` s (2 Hz)
#: for more than ``PX4_STREAM_FOR`` s (``FlightModeManager``/``Commander``'s offboard check:
#: ``offboard_control_mode`` fresh at > 2 Hz, and 1 s of it before the switch).
PX4_STREAM_WINDOW, PX4_STREAM_FOR = 0.5, 1.0
#: ``coordinate_frame`` values taken: ``MAV_FRAME_LOCAL_NED``, ``_LOCAL_OFFSET_NED``,
#: ``_BODY_NED``, ``_BODY_OFFSET_NED``.
_LOCAL_FRAMES, _BODY_FRAMES = (1, 7), (8, 9)
#: PX4's action on offboard loss (``COM_OBL_RC_ACT``) as a mode name.
_PX4_LOSS_ACTION = {0: "POSCTL", 3: "AUTO.RTL", 4: "AUTO.LAND", 5: "AUTO.LOITER"}


class KinematicVehicle:
    """A kinematic agent as a MAVLink test vehicle: an ``integrator`` agent as a multirotor
    (``MAV_TYPE_QUADROTOR``), a ``unicycle`` agent as a rover (``MAV_TYPE_GROUND_ROVER``),
    reporting ArduPilot's (``MAV_AUTOPILOT_ARDUPILOTMEGA``, ArduCopter or ArduRover mode
    numbers) or PX4's (``MAV_AUTOPILOT_PX4``) modes (see :mod:`coopgvf.flight.sitl`).

    In its guided mode it takes the velocity of ``SET_POSITION_TARGET_LOCAL_NED`` (NED, with the
    yaw rate when the type mask uses it) and moves by the agent's model and limits: an
    integrator at that velocity (its size clamped to ``v_max``, the direction kept; in a 2-D
    scenario the vertical part is ignored and the height kept), a unicycle at the horizontal
    speed clamped to ``[v_min, v_max]`` and the turn rate ``-yaw_rate`` (or, without one,
    ``k_psi`` times the heading error to the velocity's direction) clamped to
    ``turn_rate_max``. Integrated at the physics rate (the unicycle with its heading at the
    middle of each step).
    """

    def __init__(self, sysid: int, model, frame: LocalFrame, position, heading: float, dim: int,
                 *, rate: float, modes, guided_timeout: float, armed: bool = True):
        self.sysid, self.model, self.frame, self.dim = sysid, model, frame, dim
        self.modes = modes
        self.rover = model.kind == "unicycle"
        self.p = np.zeros(3)
        self.p[:dim] = np.asarray(position, dtype=float)[:dim]
        self.psi = float(heading) if math.isfinite(heading) else 0.0
        self.vel = np.zeros(3)
        self.speed = self.omega = 0.0
        self.k, self.dt = 0, 1.0 / float(rate)
        self.armed = armed
        self.guided_timeout = guided_timeout
        self.setpoint: tuple[np.ndarray, float | None] | None = None
        self.last_setpoint = self.stream_start = -math.inf
        #: steps a rover drove in reverse (ArduRover's speed sign from ``vx``)
        self.reversed_steps = 0
        self.reverse = False
        self.stopped = False
        self.events: list[str] = []
        self.geo = frame.to_geodetic(self.p)
        self.mode = ""
        self.set_mode(modes.hold, "start")

    @property
    def t(self) -> float:
        return self.k * self.dt

    def set_mode(self, mode: str, why: str) -> None:
        if mode != self.mode:
            self.events.append(f"t = {self.t:.2f} s: vehicle {self.sysid} {mode} ({why})")
        self.mode = mode
        self.setpoint, self.stopped = None, False
        self.mode_since = self.t

    def may_guide(self) -> bool:
        """Whether a request of the guided mode is accepted now (PX4: only once setpoints
        have streamed, none more than :data:`PX4_STREAM_WINDOW` s apart, for more than
        :data:`PX4_STREAM_FOR` s)."""
        t = self.t
        return not self.modes.px4 or (t - self.last_setpoint <= PX4_STREAM_WINDOW
                                      and t - self.stream_start > PX4_STREAM_FOR)

    def on_position_target(self, msg) -> None:
        frame = int(msg.coordinate_frame)
        if frame not in _LOCAL_FRAMES + _BODY_FRAMES or msg.type_mask & _IGNORE_VELOCITY:
            return  # velocities in a local or body frame only
        if self.t - self.last_setpoint > PX4_STREAM_WINDOW:
            self.stream_start = self.t
        self.last_setpoint = self.t
        if self.mode != self.modes.guided:
            return
        vn, ve = float(msg.vx), float(msg.vy)
        if frame in _BODY_FRAMES:  # body axes: x forward, y right (the yaw only)
            yaw = math.pi / 2 - self.psi
            vn, ve = (vn * math.cos(yaw) - ve * math.sin(yaw),
                      vn * math.sin(yaw) + ve * math.cos(yaw))
        lat, lon, _ = self.geo
        v = np.asarray(self.frame.local_to_enu_vector(float(lat), float(lon), ve, vn,
                                                      -msg.vz), dtype=float)
        rate = None if msg.type_mask & _IGNORE_YAW_RATE else -float(msg.yaw_rate)
        # ArduRover (GCS_MAVLink_Rover.cpp, handle_set_position_target_local_ned): with a yaw
        # or a yaw rate, the speed's sign is the sign of vx, in any frame: in LOCAL_NED a
        # southward velocity drives in reverse
        self.reverse = (self.rover and not self.modes.px4 and rate is not None
                        and float(msg.vx) < 0)
        self.setpoint, self.stopped = (v, rate), False

    def _wanted(self) -> tuple[np.ndarray, float | None]:
        """The velocity in ``{I}`` and turn rate (None: steer to the velocity) wanted now."""
        zero = (np.zeros(3), 0.0)
        if self.mode == self.modes.guided:
            if self.t - max(self.last_setpoint, self.mode_since) > self.guided_timeout:
                if self.modes.px4:  # PX4 leaves offboard: COM_OF_LOSS_T, then COM_OBL_RC_ACT
                    action = int(self.params["COM_OBL_RC_ACT"]) if hasattr(
                        self, "params") else 5
                    self.set_mode(_PX4_LOSS_ACTION.get(action, self.modes.hold),
                                  f"no setpoint for {self.guided_timeout:g} s")
                    return zero
                if not self.stopped:  # ArduPilot stops and stays in GUIDED
                    self.stopped = True
                    self.events.append(f"t = {self.t:.2f} s: vehicle {self.sysid} stopped (no "
                                       f"setpoint for {self.guided_timeout:g} s)")
                return zero
            return self.setpoint if self.setpoint is not None else zero
        if self.mode == self.modes.rtl:
            v = np.zeros(3)
            v[:2] = -0.5 * self.p[:2]
            size = float(np.linalg.norm(v))
            if size > _RTL_SPEED:
                v *= _RTL_SPEED / size
            return v, None
        return zero

    def outer(self) -> None:
        """The vehicle's response to what it is asked, within the model's limits."""
        v, rate = self._wanted()
        m = self.model
        v = np.array(v, dtype=float)
        if self.dim == 2:
            v[2] = 0.0
        if not self.rover:
            size = float(np.linalg.norm(v))
            v_max = m.v_max if m.v_max is not None else math.inf
            if size > v_max:
                v *= v_max / size
            self.vel = v
            if math.hypot(v[0], v[1]) > 0.1:  # a multirotor faces the way it goes
                self.psi = math.atan2(v[1], v[0])
            return
        horizontal = math.hypot(v[0], v[1])
        v_max = m.v_max if m.v_max is not None else math.inf
        self.speed = 0.0 if horizontal == 0 else min(max(horizontal, m.v_min), v_max)
        if rate is not None and getattr(self, "reverse", False) and \
                self.mode == self.modes.guided:
            self.speed = -self.speed
        if rate is None:
            rate = m.k_psi * wrap(math.atan2(v[1], v[0]) - self.psi) if horizontal else 0.0
        w_max = m.turn_rate_max if m.turn_rate_max is not None else math.inf
        self.omega = min(max(rate, -w_max), w_max)

    def advance(self) -> None:
        dt = self.dt
        if self.speed < 0:
            if not self.reversed_steps:
                self.events.append(f"t = {self.t:.2f} s: vehicle {self.sysid} drives in "
                                   "reverse (a setpoint with vx < 0)")
            self.reversed_steps += 1
        if self.rover:
            mid = self.psi + 0.5 * self.omega * dt
            self.vel = np.array([self.speed * math.cos(mid), self.speed * math.sin(mid), 0.0])
            self.psi += self.omega * dt
        self.p += self.vel * dt
        self.k += 1

    def telemetry(self, mav, frame: LocalFrame, wanted) -> list[Any]:
        """``GLOBAL_POSITION_INT``, ``ATTITUDE``, ``VFR_HUD`` of the present state (those
        named in ``wanted``)."""
        ms = round(self.t * 1000)
        lat, lon, alt = (float(c) for c in frame.to_geodetic(self.p))
        self.geo = (lat, lon, alt)
        e, n, u = frame.enu_to_local_vector(lat, lon, self.vel)
        yaw = wrap(math.pi / 2 - self.psi)  # NED: from north, clockwise
        out = []
        if "GLOBAL_POSITION_INT" in wanted:
            out.append(mav.global_position_int_encode(
                ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                round((alt - frame.altitude) * 1000), round(n * 100), round(e * 100),
                round(-u * 100), round(math.degrees(yaw) * 100) % 36000))
        if "ATTITUDE" in wanted:
            out.append(mav.attitude_encode(ms, 0.0, 0.0, yaw, 0.0, 0.0, -self.omega))
        if "VFR_HUD" in wanted:
            ground = math.hypot(e, n)
            out.append(mav.vfr_hud_encode(ground, ground, round(math.degrees(yaw)) % 360, 0,
                                          alt, u))
        return out

    def heartbeat(self, ml, mav):
        kind = ml.MAV_TYPE_GROUND_ROVER if self.rover else ml.MAV_TYPE_QUADROTOR
        pilot = ml.MAV_AUTOPILOT_PX4 if self.modes.px4 else ml.MAV_AUTOPILOT_ARDUPILOTMEGA
        return heartbeat(ml, mav, self, kind, pilot)

    def close(self) -> None:
        pass
