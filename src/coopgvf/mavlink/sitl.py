"""``coopgvf sitl``: the JSBSim aircraft of a scenario as MAVLink 2 *test vehicles*.

This is a test vehicle for ``coopgvf fly``, not an autopilot: every ``model = "jsbsim"``
agent of a scenario is one JSBSim aircraft (:class:`~coopgvf.aircraft.jsbsim_model.
JSBSimAircraft`) flown by the PID inner loops of :mod:`coopgvf.aircraft.autopilot`, and is
seen on the link as system id = its agent number, component 1, ``MAV_TYPE_FIXED_WING``,
``MAV_AUTOPILOT_GENERIC``, with ArduPlane's mode numbers (:data:`~.link.MODES`).

Sent, in the vehicles' simulated time (``time_boot_ms`` = JSBSim's time since the trim):
``HEARTBEAT`` at 1 Hz (mode, armed), ``GLOBAL_POSITION_INT`` and ``ATTITUDE`` at ``--rate``
(50 Hz by default), ``VFR_HUD`` at 10 Hz (altitudes are heights above the WGS84 ellipsoid,
JSBSim's sea level), ``COMMAND_ACK`` for every command.

Modes (``custom_mode``):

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
import sys
import time
from typing import Any

import numpy as np

from coopgvf.aircraft.autopilot import Autopilot
from coopgvf.aircraft.geodesy import LocalFrame
from coopgvf.aircraft.jsbsim_model import JSBSimAircraft
from coopgvf.aircraft.loop import flight_settings, make_aircraft
from coopgvf.errors import CoopGVFError
from coopgvf.mavlink.link import MODE_NAMES, MODES, Receiver, open_link, roll_pitch

__all__ = ["TestVehicle", "cli_main", "serve"]

_BANK_CRUISE = 0.35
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


def _vehicles(scenario, guided_timeout: float, armed: bool,
              agents=None) -> list[TestVehicle]:
    system = scenario.build_system()
    settings = flight_settings(scenario, system)
    out: list[TestVehicle] = []
    try:
        for i, a in enumerate(scenario.agents):
            if a.model != "jsbsim" or (agents is not None and i + 1 not in agents):
                continue
            plane = make_aircraft(system, settings, i)
            out.append(TestVehicle(i + 1, plane, guided_timeout=guided_timeout, armed=armed))
    except BaseException:
        for tv in out:
            tv.plane.close()
        raise
    if not out:
        raise CoopGVFError(f"scenario {scenario.name!r} has no model = \"jsbsim\" agent to serve")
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
        if vehicle.plane.t >= self.mute.get(vehicle.sysid, math.inf):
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


def _heartbeat(mu, mav, tv: TestVehicle):
    ml = mu.mavlink
    base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if tv.armed:
        base |= ml.MAV_MODE_FLAG_SAFETY_ARMED
    if tv.mode == "GUIDED":
        base |= ml.MAV_MODE_FLAG_GUIDED_ENABLED
    return mav.heartbeat_encode(ml.MAV_TYPE_FIXED_WING, ml.MAV_AUTOPILOT_GENERIC, base,
                                MODES[tv.mode], ml.MAV_STATE_ACTIVE)


def _handle(mu, link: _Link, by_id: dict[int, TestVehicle], msg) -> None:
    ml = mu.mavlink
    kind = msg.get_type()
    tv = by_id.get(getattr(msg, "target_system", -1))
    if tv is None:
        return
    if kind == "SET_ATTITUDE_TARGET":
        tv.on_attitude_target(msg.q)
        return
    if kind != "COMMAND_LONG":
        return
    result = ml.MAV_RESULT_ACCEPTED
    if msg.command == ml.MAV_CMD_DO_SET_MODE:
        mode = MODE_NAMES.get(int(msg.param2))
        if mode is None or not int(msg.param1) & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result = ml.MAV_RESULT_UNSUPPORTED
        elif mode == "GUIDED" and not tv.armed:
            result = ml.MAV_RESULT_DENIED
        else:
            tv.set_mode(mode, "requested")
    elif msg.command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
        tv.armed = bool(round(msg.param1))
        tv.events.append(f"t = {tv.plane.t:.2f} s: vehicle {tv.sysid} "
                         f"{'armed' if tv.armed else 'disarmed'}")
    elif msg.command == ml.MAV_CMD_DO_CHANGE_SPEED:
        if int(msg.param1) in (0, 1) and msg.param2 > 0 and tv.mode == "GUIDED":
            tv.airspeed_cmd = float(msg.param2)
        else:
            result = ml.MAV_RESULT_DENIED
    else:
        result = ml.MAV_RESULT_UNSUPPORTED
    link.send(tv, link.conn.mav.command_ack_encode(msg.command, result))
    link.flush()


def serve(scenario, url: str | list[str], *, speedup: float = 1.0, duration: float | None = None,
          rate: float = 50.0, guided_timeout: float = 3.0, loss: float = 0.0, seed: int = 0,
          mute: dict[int, float] | None = None, armed: bool = True,
          agents=None) -> dict[str, Any]:
    """Serve the scenario's JSBSim agents on ``url`` (one or several links) for ``duration``
    s of vehicle time.

    Returns a summary: vehicles, flown time, wall time, packets sent and dropped, events.
    """
    for name, value, ok in (("speedup", speedup, speedup >= 0),
                            ("rate", rate, 1 <= rate <= 200),
                            ("guided-timeout", guided_timeout, guided_timeout > 0),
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
    vehicles = _vehicles(scenario, guided_timeout, armed, agents)
    conns = []
    try:
        for u in [url] if isinstance(url, str) else url:
            conns.append(open_link(u, source_system=vehicles[0].sysid, source_component=1))
        from coopgvf.mavlink.link import mavutil

        mu = mavutil()
        link = _Link(conns, loss, seed, mute or {})
        by_id = {tv.sysid: tv for tv in vehicles}
        dt = vehicles[0].plane.dt
        n_steps = round(t_end / dt)
        every_tel = max(1, round(1.0 / rate / dt))
        every_hb = max(1, round(1.0 / dt))
        every_hud = max(every_tel, round(1.0 / HUD_RATE / dt / every_tel) * every_tel)
        wall0 = time.monotonic()
        mav = link.conn.mav
        held = [tv.inner_commands() for tv in vehicles]
        k = 0
        for k in range(n_steps + 1):
            t = k * dt
            for msg in link.receive():
                _handle(mu, link, by_id, msg)
            if k % every_hb == 0:
                for tv in vehicles:
                    link.send(tv, _heartbeat(mu, mav, tv))
            if k % every_tel == 0:  # the outer loops run at the telemetry rate
                for j, tv in enumerate(vehicles):
                    for msg in _telemetry(mav, tv, frame, k % every_hud == 0):
                        link.send(tv, msg)
                    held[j] = tv.inner_commands()
            elif any(tv.mode == "GUIDED" for tv in vehicles):
                held = [tv.inner_commands() if tv.mode == "GUIDED" else h
                        for tv, h in zip(vehicles, held, strict=True)]
            link.flush()
            for tv, h in zip(vehicles, held, strict=True):
                tv.step(*h)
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
            tv.plane.close()


def _parse_mute(items) -> dict[int, float]:
    out = {}
    for item in items or ():
        try:
            agent, t = item.split(":")
            out[int(agent)] = float(t)
        except ValueError:
            raise CoopGVFError(f"--mute: expected AGENT:SECONDS, got {item!r}") from None
    return out


def cli_main(args) -> int:
    """``coopgvf sitl``: serve until ``--duration`` of vehicle time is flown."""
    from coopgvf.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    summary = serve(scenario, args.mavlink, speedup=args.speedup, duration=args.duration,
                    rate=args.rate, guided_timeout=args.guided_timeout, loss=args.loss,
                    seed=args.seed, mute=_parse_mute(args.mute), armed=not args.disarmed,
                    agents=set(args.agent) if args.agent else None)
    print(f"sitl: received {summary['received']}", file=sys.stderr)
    for e in summary["events"]:
        print(e, file=sys.stderr)
    print(f"sitl: {len(summary['vehicles'])} vehicles flew {summary['flown_s']:.1f} s in "
          f"{summary['wall_s']:.1f} s wall; {summary['packets_sent']} packets, "
          f"{summary['packets_dropped']} dropped by --loss")
    return 0
