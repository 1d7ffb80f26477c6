"""``coopgvf sitl``: the aircraft and kinematic agents of a scenario as MAVLink 2 *test
vehicles*.

This is a test vehicle for ``coopgvf fly``, not an autopilot: every ``model = "jsbsim"``
agent of a scenario is one JSBSim aircraft (:class:`~coopgvf.model.flight_dynamics.airframe.
JSBSimAircraft`) flown by the PID inner loops of :mod:`coopgvf.model.flight_dynamics.autopilot`,
and is
seen on the link as system id = its agent number, component 1, ``MAV_TYPE_FIXED_WING``,
``MAV_AUTOPILOT_GENERIC``, with ArduPlane's mode numbers (:data:`~.link.ARDUPLANE`). Every
``integrator`` and ``unicycle`` agent is a :class:`KinematicVehicle` (a multirotor, a rover)
that takes velocity setpoints, with ArduCopter's or ArduRover's modes, or PX4's
(``--autopilot px4``); see that class.

Sent, in the vehicles' simulated time (``time_boot_ms`` = JSBSim's time since the trim):
``HEARTBEAT`` at 1 Hz (mode, armed), ``GLOBAL_POSITION_INT`` and ``ATTITUDE`` at ``--rate``
(50 Hz by default), ``VFR_HUD`` at 10 Hz (altitudes are heights above the WGS84 ellipsoid,
JSBSim's sea level), ``COMMAND_ACK`` for every command.

Modes of the aircraft (``custom_mode``):

- ``CRUISE`` (7), the mode at start: hold the course and the altitude of the moment the mode
  is entered, at the trim airspeed.
- ``GUIDED`` (15), on ``MAV_CMD_DO_SET_MODE`` while armed: roll from ``SET_ATTITUDE_TARGET``
  (its quaternion; the pitch is taken as the flight-path angle, ``hdot = V sin(pitch)``:
  this vehicle's autopilot holds a climb rate), airspeed from ``MAV_CMD_DO_CHANGE_SPEED``
  (speed type 0 or 1). No attitude target for ``--guided-timeout`` seconds (3, vehicle time)
  falls back to ``CRUISE``.
- ``LOITER`` (12): a left circle at 0.35 rad of bank at the altitude of entry.
- ``RTL`` (11): cruise toward the origin of ``{I}`` at the altitude of entry.

``MAV_CMD_COMPONENT_ARM_DISARM`` sets the armed flag (the aircraft is trimmed in the air and
armed at start; ``--disarmed`` starts it disarmed); guided is refused while disarmed.

Several links: every packet goes to each, and a ``DEBUG_FLOAT_ARRAY`` (the theta message)
arriving on one is forwarded to the others, as an autopilot routes it; ``--agent N`` serves
only some agents. Test features: ``--loss P --seed S`` drops each packet, both ways, with
probability ``P`` (seeded); ``--mute AGENT:T`` stops that vehicle's messages at vehicle time
``T``.
Time runs ``--speedup`` times faster than the wall clock (as fast as it can if 0).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from coopgvf.engine.jsbsim_flight import make_aircraft
from coopgvf.errors import CoopGVFError
from coopgvf.flight.link import ARDUPLANE, Receiver, open_link, roll_pitch
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot
from coopgvf.model.geodesy import LocalFrame

__all__ = ["KinematicVehicle", "TestVehicle", "serve"]

_BANK_CRUISE = 0.35
#: Default guided timeouts, s: ArduPilot's (``GUIDED_TIMEOUT``, ``GUID_TIMEOUT``) and PX4's
#: offboard loss timeout (``COM_OF_LOSS_T``).
ARDUPILOT_TIMEOUT, PX4_TIMEOUT = 3.0, 1.0
#: Rate of VFR_HUD (the airspeed), Hz of vehicle time.
HUD_RATE = 10.0
#: Largest UDP datagram sent, bytes (below the usual 1500-byte MTU).
_DATAGRAM = 1400


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class TestVehicle:
    """One JSBSim aircraft with modes, as the link sees it (see the module's notes)."""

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
            roll = max(-_BANK_CRUISE, min(_BANK_CRUISE, 1.0 * _wrap(course - chi)))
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
        return _telemetry(mav, self, frame, hud)

    def heartbeat(self, ml, mav):
        return _heartbeat(ml, mav, self, ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_GENERIC)

    def close(self) -> None:
        self.plane.close()


#: ``SET_POSITION_TARGET_LOCAL_NED.type_mask`` bits: velocity ignored, yaw rate ignored.
_IGNORE_VELOCITY, _IGNORE_YAW_RATE = 0b111000, 1 << 11
#: Speed of a kinematic test vehicle's RTL, at most, m/s.
_RTL_SPEED = 2.0
#: How recent a setpoint must be for PX4 to accept OFFBOARD, s.
PX4_STREAM_WINDOW = 0.5


class KinematicVehicle:
    """A kinematic agent as a MAVLink test vehicle: an ``integrator`` agent as a multirotor
    (``MAV_TYPE_QUADROTOR``), a ``unicycle`` agent as a rover (``MAV_TYPE_GROUND_ROVER``),
    reporting ArduPilot's (``MAV_AUTOPILOT_ARDUPILOTMEGA``, ArduCopter or ArduRover mode
    numbers) or PX4's (``MAV_AUTOPILOT_PX4``) modes (see the module's notes).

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
        self.last_setpoint = -math.inf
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
        """Whether a request of the guided mode is accepted now (PX4: only while setpoints
        stream, the newest at most :data:`PX4_STREAM_WINDOW` s old)."""
        return not self.modes.px4 or self.t - self.last_setpoint <= PX4_STREAM_WINDOW

    def on_position_target(self, msg) -> None:
        if msg.coordinate_frame != 1 or msg.type_mask & _IGNORE_VELOCITY:
            return  # MAV_FRAME_LOCAL_NED velocities only
        self.last_setpoint = self.t
        if self.mode != self.modes.guided:
            return
        lat, lon, _ = self.geo
        v = self.frame.local_to_enu_vector(float(lat), float(lon), msg.vy, msg.vx, -msg.vz)
        rate = None if msg.type_mask & _IGNORE_YAW_RATE else -float(msg.yaw_rate)
        self.setpoint, self.stopped = (v, rate), False

    def _wanted(self) -> tuple[np.ndarray, float | None]:
        """The velocity in ``{I}`` and turn rate (None: steer to the velocity) wanted now."""
        zero = (np.zeros(3), 0.0)
        if self.mode == self.modes.guided:
            if self.t - max(self.last_setpoint, self.mode_since) > self.guided_timeout:
                if self.modes.px4:  # PX4 leaves offboard when setpoints stop
                    self.set_mode(self.modes.hold,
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
        if rate is None:
            rate = m.k_psi * _wrap(math.atan2(v[1], v[0]) - self.psi) if horizontal else 0.0
        w_max = m.turn_rate_max if m.turn_rate_max is not None else math.inf
        self.omega = min(max(rate, -w_max), w_max)

    def advance(self) -> None:
        dt = self.dt
        if self.rover:
            mid = self.psi + 0.5 * self.omega * dt
            self.vel = np.array([self.speed * math.cos(mid), self.speed * math.sin(mid), 0.0])
            self.psi += self.omega * dt
        self.p += self.vel * dt
        self.k += 1

    def telemetry(self, mav, frame: LocalFrame, hud: bool) -> list[Any]:
        """``GLOBAL_POSITION_INT`` and ``ATTITUDE`` (and ``VFR_HUD``) of the present state."""
        ms = round(self.t * 1000)
        lat, lon, alt = (float(c) for c in frame.to_geodetic(self.p))
        self.geo = (lat, lon, alt)
        e, n, u = frame.enu_to_local_vector(lat, lon, self.vel)
        yaw = _wrap(math.pi / 2 - self.psi)  # NED: from north, clockwise
        out = [mav.global_position_int_encode(
                   ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                   round((alt - frame.altitude) * 1000), round(n * 100), round(e * 100),
                   round(-u * 100), round(math.degrees(yaw) * 100) % 36000),
               mav.attitude_encode(ms, 0.0, 0.0, yaw, 0.0, 0.0, -self.omega)]
        if hud:
            ground = math.hypot(e, n)
            out.append(mav.vfr_hud_encode(ground, ground, round(math.degrees(yaw)) % 360, 0,
                                          alt, u))
        return out

    def heartbeat(self, ml, mav):
        kind = ml.MAV_TYPE_GROUND_ROVER if self.rover else ml.MAV_TYPE_QUADROTOR
        pilot = ml.MAV_AUTOPILOT_PX4 if self.modes.px4 else ml.MAV_AUTOPILOT_ARDUPILOTMEGA
        return _heartbeat(ml, mav, self, kind, pilot)

    def close(self) -> None:
        pass


#: ``sitl --autopilot``: the firmware whose modes the kinematic test vehicles report.
AUTOPILOTS = ("ardupilot", "px4")
#: The agent models served as kinematic test vehicles.
KINEMATIC = ("integrator", "unicycle")


def _vehicles(scenario, guided_timeout: float | None, armed: bool, agents=None,
              autopilot: str = "ardupilot") -> list:
    """The test vehicles of the scenario's ``jsbsim``, ``integrator`` and ``unicycle`` agents
    (``agents``: only those numbers); ``guided_timeout`` None is the firmware's default."""
    from coopgvf.flight.link import ARDUCOPTER, ARDUROVER, PX4
    from coopgvf.model.vehicles import IntegratorModel

    system = scenario.build_system()
    settings = scenario.flight_settings()
    models = getattr(system, "vehicles", None) or [IntegratorModel()] * system.n_agents
    headings = getattr(system, "headings", None)
    out: list = []
    try:
        for i, a in enumerate(scenario.agents):
            if agents is not None and i + 1 not in agents:
                continue
            if a.model == "jsbsim":
                plane = make_aircraft(system, settings, i)
                out.append(TestVehicle(i + 1, plane, armed=armed, guided_timeout=(
                    ARDUPILOT_TIMEOUT if guided_timeout is None else guided_timeout)))
            elif a.model in KINEMATIC:
                rover = a.model == "unicycle"
                modes = PX4 if autopilot == "px4" else ARDUROVER if rover else ARDUCOPTER
                default = PX4_TIMEOUT if modes.px4 else ARDUPILOT_TIMEOUT
                out.append(KinematicVehicle(
                    i + 1, models[i], settings.origin, system.positions[i],
                    float(headings[i]) if headings is not None else math.nan, system.dim,
                    rate=settings.physics_rate, modes=modes, armed=armed,
                    guided_timeout=default if guided_timeout is None else guided_timeout))
    except BaseException:
        for tv in out:
            tv.close()
        raise
    if not out:
        raise CoopGVFError(f"scenario {scenario.name!r} has no agent to serve (model = "
                           "\"jsbsim\", \"integrator\" or \"unicycle\")")
    return out


class _Link:
    """The connections with the test features: seeded loss both ways, muted vehicles.

    The packets of one JSBSim step are sent together, several MAVLink packets in one UDP
    datagram of at most :data:`_DATAGRAM` bytes, as autopilots do; ``--loss`` drops MAVLink
    packets one by one, before they are grouped. With several links every packet goes to
    each, and a ``DEBUG_FLOAT_ARRAY`` (the theta message) that arrives on one is forwarded to
    the others, as an autopilot routes it.
    """

    def __init__(self, conns, loss: float, seed: int, mute: dict[int, float]):
        self.conns, self.loss, self.mute = list(conns), loss, mute
        self.conn = self.conns[0]
        self.rng = np.random.default_rng(seed)
        self.sent = self.dropped = 0
        self.pending: list[bytes] = []
        self.received: dict[str, int] = {}
        self.readers = [Receiver(c) for c in self.conns]

    def send(self, vehicle: TestVehicle, msg) -> None:
        if vehicle.t >= self.mute.get(vehicle.sysid, math.inf):
            return
        self.sent += 1
        if self.loss and self.rng.random() < self.loss:
            self.dropped += 1
            return
        mav = self.conn.mav
        mav.srcSystem, mav.srcComponent = vehicle.sysid, 1
        self.pending.append(bytes(msg.pack(mav)))
        mav.seq = (mav.seq + 1) % 256

    def _write(self, data: bytes, skip=None) -> None:
        for c in self.conns:
            if c is not skip:
                c.write(data)

    def flush(self) -> None:
        chunk = b""
        for packet in self.pending:
            if chunk and len(chunk) + len(packet) > _DATAGRAM:
                self._write(chunk)
                chunk = b""
            chunk += packet
        if chunk:
            self._write(chunk)
        self.pending.clear()

    def receive(self):
        for conn, reader in zip(self.conns, self.readers, strict=True):
            for msg in reader.poll(0.0):
                if self.loss and self.rng.random() < self.loss:
                    continue
                kind = msg.get_type()
                self.received[kind] = self.received.get(kind, 0) + 1
                if kind == "DEBUG_FLOAT_ARRAY" and len(self.conns) > 1:
                    self._write(bytes(msg.get_msgbuf()), skip=conn)
                yield msg


_FT = 0.3048


def _telemetry(mav, tv: TestVehicle, frame: LocalFrame, hud: bool) -> list[Any]:
    """JSBSim's own geodetic position (its sea level is the WGS84 ellipsoid) and local NED
    velocity, attitude and true airspeed, as MAVLink messages."""
    p = tv.plane
    ms = round(p.t * 1000)
    lat, lon, alt = p["position/lat-geod-deg"], p["position/long-gc-deg"], \
        p["position/h-sl-meters"]
    n, e, d = (p[f"velocities/v-{k}-fps"] * _FT for k in ("north", "east", "down"))
    yaw = p["attitude/psi-rad"]  # NED yaw: from north, clockwise, [0, 2 pi)
    hdg = round(math.degrees(yaw) * 100) % 36000
    out = [
        mav.global_position_int_encode(ms, round(lat * 1e7), round(lon * 1e7),
                                       round(alt * 1000), round((alt - frame.altitude) * 1000),
                                       round(n * 100), round(e * 100), round(d * 100), hdg),
        mav.attitude_encode(ms, p["attitude/phi-rad"], p["attitude/theta-rad"], _wrap(yaw),
                            p["velocities/p-rad_sec"], p["velocities/q-rad_sec"],
                            p["velocities/r-rad_sec"])]
    if hud:
        out.append(mav.vfr_hud_encode(p["velocities/vt-fps"] * _FT, math.hypot(n, e),
                                      round(math.degrees(yaw)) % 360,
                                      round(100 * p["fcs/throttle-cmd-norm"]), alt, -d))
    return out


def _heartbeat(ml, mav, tv, mav_type: int, autopilot: int):
    base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if tv.armed:
        base |= ml.MAV_MODE_FLAG_SAFETY_ARMED
    if tv.mode == tv.modes.guided:
        base |= ml.MAV_MODE_FLAG_GUIDED_ENABLED
    return mav.heartbeat_encode(mav_type, autopilot, base, tv.modes.numbers[tv.mode],
                                ml.MAV_STATE_ACTIVE)


def _handle(mu, link: _Link, by_id: dict, msg) -> None:
    ml = mu.mavlink
    kind = msg.get_type()
    tv = by_id.get(getattr(msg, "target_system", -1))
    if tv is None:
        return
    if kind == "SET_ATTITUDE_TARGET":
        if isinstance(tv, TestVehicle):
            tv.on_attitude_target(msg.q)
        return
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        if isinstance(tv, KinematicVehicle):
            tv.on_position_target(msg)
        return
    if kind != "COMMAND_LONG":
        return
    result = ml.MAV_RESULT_ACCEPTED
    if msg.command == ml.MAV_CMD_DO_SET_MODE:
        mode = tv.modes.from_request(msg.param2, msg.param3)
        if mode is None or not int(msg.param1) & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = ml.MAV_RESULT_UNSUPPORTED
        elif mode == tv.modes.guided and not tv.armed:
            result = ml.MAV_RESULT_DENIED
        elif mode == tv.modes.guided and isinstance(tv, KinematicVehicle) and not tv.may_guide():
            result = ml.MAV_RESULT_TEMPORARILY_REJECTED
            tv.events.append(f"t = {tv.t:.2f} s: vehicle {tv.sysid} refused {mode} (no "
                             "setpoints streaming)")
        else:
            tv.set_mode(mode, "requested")
    elif msg.command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
        tv.armed = bool(round(msg.param1))
        tv.events.append(f"t = {tv.t:.2f} s: vehicle {tv.sysid} "
                         f"{'armed' if tv.armed else 'disarmed'}")
    elif msg.command == ml.MAV_CMD_DO_CHANGE_SPEED and isinstance(tv, TestVehicle):
        if int(msg.param1) in (0, 1) and msg.param2 > 0 and tv.mode == "GUIDED":
            tv.airspeed_cmd = float(msg.param2)
        else:
            result = ml.MAV_RESULT_DENIED
    else:
        result = ml.MAV_RESULT_UNSUPPORTED
    link.send(tv, link.conn.mav.command_ack_encode(msg.command, result))
    link.flush()


def serve(scenario, url: str | list[str], *, speedup: float = 1.0, duration: float | None = None,
          rate: float = 50.0, guided_timeout: float | None = None, loss: float = 0.0,
          seed: int = 0, mute: dict[int, float] | None = None, armed: bool = True,
          agents=None, autopilot: str = "ardupilot") -> dict[str, Any]:
    """Serve the scenario's JSBSim and kinematic agents on ``url`` (one or several links) for
    ``duration`` s of vehicle time.

    ``guided_timeout`` None is each firmware's default (:data:`ARDUPILOT_TIMEOUT`, or
    :data:`PX4_TIMEOUT` for PX4's); ``autopilot`` (``"ardupilot"`` or ``"px4"``) is the
    firmware the kinematic vehicles report (the JSBSim aircraft use ArduPlane's numbers).
    Returns a summary: vehicles, flown time, wall time, packets sent and dropped, events.
    """
    if autopilot not in AUTOPILOTS:
        raise CoopGVFError(f"--autopilot must be one of {', '.join(AUTOPILOTS)}, got "
                           f"{autopilot!r}")
    timeout = ARDUPILOT_TIMEOUT if guided_timeout is None else guided_timeout
    for name, value, ok in (("speedup", speedup, speedup >= 0),
                            ("rate", rate, 1 <= rate <= 200),
                            ("guided-timeout", timeout, timeout > 0),
                            ("loss", loss, 0 <= loss < 1)):
        if not (math.isfinite(value) and ok):
            raise CoopGVFError(f"--{name}: {value!r} is out of range (speedup >= 0, rate 1-200 "
                               "Hz, guided-timeout > 0 s, loss in [0, 1))")
    t_end = float(scenario.t_end if duration is None else duration)
    if not (math.isfinite(t_end) and t_end > 0):
        raise CoopGVFError(f"--duration must be > 0 s, got {duration!r}")
    from coopgvf.scenario.environment import OriginSpec

    o = scenario.origin or OriginSpec()
    frame = LocalFrame(o.latitude, o.longitude, o.altitude)
    if agents is not None:
        n = len(scenario.agents)
        wrong = [a for a in agents if not 1 <= a <= n]
        if wrong:
            raise CoopGVFError(f"--agent must be 1..{n} (the scenario's agents), got {wrong[0]}")
    vehicles = _vehicles(scenario, guided_timeout, armed, agents, autopilot)
    conns = []
    try:
        for u in [url] if isinstance(url, str) else url:
            conns.append(open_link(u, source_system=vehicles[0].sysid, source_component=1))
        from coopgvf.flight.link import mavutil

        mu = mavutil()
        ml = mu.mavlink
        link = _Link(conns, loss, seed, mute or {})
        by_id = {tv.sysid: tv for tv in vehicles}
        dt = vehicles[0].dt
        n_steps = round(t_end / dt)
        every_tel = max(1, round(1.0 / rate / dt))
        every_hb = max(1, round(1.0 / dt))
        every_hud = max(every_tel, round(1.0 / HUD_RATE / dt / every_tel) * every_tel)
        wall0 = time.monotonic()
        mav = link.conn.mav
        for tv in vehicles:
            tv.outer()
        k = 0
        for k in range(n_steps + 1):
            t = k * dt
            for msg in link.receive():
                _handle(mu, link, by_id, msg)
            if k % every_hb == 0:
                for tv in vehicles:
                    link.send(tv, tv.heartbeat(ml, mav))
            if k % every_tel == 0:  # the outer loops run at the telemetry rate
                for tv in vehicles:
                    for msg in tv.telemetry(mav, frame, k % every_hud == 0):
                        link.send(tv, msg)
                    tv.outer()
            else:  # and at every step in the guided mode
                for tv in vehicles:
                    if tv.mode == tv.modes.guided:
                        tv.outer()
            link.flush()
            for tv in vehicles:
                tv.advance()
            if speedup > 0:
                ahead = wall0 + (t + dt) / speedup - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
        wall = time.monotonic() - wall0
        events = [e for tv in vehicles for e in tv.events]
        return {"vehicles": [tv.sysid for tv in vehicles], "flown_s": k * dt, "wall_s": wall,
                "packets_sent": link.sent, "packets_dropped": link.dropped, "events": events,
                "received": link.received}
    finally:
        for c in conns:
            c.close()
        for tv in vehicles:
            tv.close()
