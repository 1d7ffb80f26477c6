"""``coopgvf fly``: the cooperative guidance of a scenario sent to vehicles over MAVLink 2.

Agent ``i`` of the scenario is the vehicle whose MAVLink system id is ``i`` (component 1;
``[[agents]] system_id`` overrides it), heard on any of the links (each vehicle is commanded
on the link it was last heard on; ``--agent`` guides only some agents, one ``fly`` per vehicle
on board). For
each vehicle ``fly`` reads ``HEARTBEAT`` (mode, armed), ``GLOBAL_POSITION_INT`` (position,
ground velocity, ``time_boot_ms``), ``ATTITUDE`` (roll, pitch, yaw) and ``VFR_HUD``
(airspeed); converts the position to ``{I}`` through ``[origin]``
(:class:`~coopgvf.model.geodesy.LocalFrame`, pymap3d); and runs the agent's
:class:`~coopgvf.model.controller.Controller` at ``[control] rate`` on the vehicle's own clock: tick
``n`` runs when a position stamped ``n / rate`` or later has arrived, so a simulator running
faster than real time is flown the same way. The guidance's ground-velocity command goes
through the wind triangle of the JSBSim loop (:mod:`coopgvf.model.flight_dynamics.air_data`, the
aircraft's
own wind estimate) and becomes, in the vehicle's guided mode:

- ``SET_ATTITUDE_TARGET`` at every tick: the roll (clamped to ``bank_max``) and, as the
  pitch, the flight-path angle ``asin(hdot_c / V_c)`` (clamped to ``climb_rate_max``); yaw
  the current one; body rates and thrust ignored (``type_mask`` 71);
- ``COMMAND_LONG MAV_CMD_DO_CHANGE_SPEED`` (airspeed, clamped to ``[v_min, v_max]``) every
  0.2 s of vehicle time.

Why these: the guidance commands a course *rate* (a roll, in a coordinated turn), which the
heading command of ArduPlane's guided mode (a course to reach, through its own lateral loop)
cannot carry without an extra lag; the roll attitude target is what ArduPlane GUIDED accepts
directly (for ``GUIDED_TIMEOUT`` seconds, so it is streamed), and the airspeed stays with the
autopilot's own speed loop through the standard change-speed command instead of a raw thrust.

Multirotors (``integrator`` agents) and rovers (``unicycle`` agents), in ArduPilot's GUIDED or
PX4's OFFBOARD (the firmware from the ``HEARTBEAT``: :func:`~coopgvf.flight.link.modes_of`),
get one ``SET_POSITION_TARGET_LOCAL_NED`` velocity setpoint per command
(``MAV_FRAME_LOCAL_NED``): the integrator's velocity (clamped to ``v_max``), or the unicycle's
speed along its heading with the yaw rate ``-omega`` (the turn rate, counter-clockwise about
up, is a clockwise yaw rate about down), turned from ``{I}`` (east-north-up) into the NED axes
at the vehicle. PX4 takes OFFBOARD only while setpoints stream: with ``--engage``,
zero-velocity setpoints are streamed before the request. A 2-D scenario flies in the
horizontal plane (the altitude is not guided; the vertical setpoint is 0).

Each agent's ``theta`` is broadcast as a ``CGVF_THETA`` message (:mod:`coopgvf.flight.
theta`) at the ``[communication] rate`` (the control rate without the section); what arrives,
from this process's other agents or from the link, is kept per neighbour and estimated by the
communication model's settings (:class:`~coopgvf.engine.communication.Communication`: extrapolate or
hold, the rate sent ``"guidance"`` or ``"total"``, the timeout).

Safety: nothing is commanded to a vehicle that is not armed and in its guided mode
(``GUIDED``, PX4 ``OFFBOARD``); ``--engage`` requests it (once a second until the vehicle
reports it, and never again after it has left it); without it ``fly`` waits and says for
what. A vehicle whose position is older than
``--telemetry-timeout`` (1 s, wall clock) is not commanded until fresh telemetry arrives again,
and that is logged. With ``[safety]`` a vehicle leaving the radius around the origin or the
altitude band is sent a ``RTL`` (or ``LOITER``) mode request and no more guidance. SIGINT and
SIGTERM stop commanding and close the logs: DIR/results.nc, DIR/summary.json and
DIR/flight.mcap (:func:`coopgvf.outputs.export.mcap.write_mcap`), of this process's agents.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coopgvf.engine.communication import Communication
from coopgvf.engine.jsbsim_flight import SERIES, FlightSettings, TargetTicks, flight_result
from coopgvf.errors import CoopGVFError
from coopgvf.flight.link import ARDUPLANE, LinkError, Receiver, modes_of, open_link, quaternion
from coopgvf.flight.theta import ThetaMessage, ThetaMessageError, decode, encode
from coopgvf.model.controller import Controller
from coopgvf.model.flight_dynamics.air_data import WindEstimator, command_in_wind
from coopgvf.model.geodesy import LocalFrame

__all__ = ["FlyOptions", "fly"]

#: ``SET_ATTITUDE_TARGET.type_mask``: ignore the body rates (bits 0-2) and the thrust (bit 6).
TYPE_MASK = 0b1000111
#: ``SET_POSITION_TARGET_LOCAL_NED.type_mask`` of a velocity setpoint: position (bits 0-2),
#: acceleration (6-8), yaw (10) and yaw rate (11) ignored (integrators: multirotors).
VELOCITY_MASK = 0b110111000111
#: The same with the yaw rate used (unicycles: rovers).
VELOCITY_YAW_RATE_MASK = 0b010111000111
#: The agent models ``fly`` guides, by family.
FIXED_WING_MODELS, KINEMATIC_MODELS = ("jsbsim", "fixed-wing"), ("integrator", "unicycle")
_SPEED_EVERY = 0.2
#: PX4: wall seconds of streamed setpoints before OFFBOARD is first requested.
_PX4_STREAM_FIRST = 0.5
#: Broadcast rate of ``CGVF_THETA`` on the link without ``[communication]``, Hz.
THETA_RATE = 10.0


@dataclass
class FlyOptions:
    """What ``coopgvf fly`` is asked to do (the command line's options)."""

    urls: tuple[str, ...]
    engage: bool = False
    agents: tuple[int, ...] | None = None
    duration: float | None = None
    telemetry_timeout: float = 1.0
    wait: float = 10.0
    out: Path | None = None
    force: bool = False
    source_system: int = 255
    source_component: int = 190


@dataclass
class _Vehicle:
    agent: int
    ctrl: Controller
    wind: WindEstimator
    sysid: int
    kind: str = "fixed-wing"  # or "integrator", "unicycle"
    modes: Any = None  # the link.Modes of its firmware, from its first HEARTBEAT
    refused: str = ""  # why this vehicle is never commanded (its HEARTBEAT's type)
    attitude: bool = False  # an ATTITUDE has arrived
    geo: Any = None  # (latitude, longitude) of the newest position
    stream_since: float | None = None  # PX4: wall time the setpoint stream began
    heartbeat: Any = None
    mode: str = ""
    armed: bool = False
    pos: Any = None  # (t_vehicle, position, velocity, wall) of the newest GLOBAL_POSITION_INT
    raw: list = field(default_factory=list)  # GLOBAL_POSITION_INTs not yet used, as numbers
    wind_t: float | None = None
    roll: float = 0.0
    pitch: float = 0.0
    yaw_ned: float = 0.0
    airspeed: float | None = None
    tick: int = 0
    engaged_once: bool = False
    last_request: float = -math.inf
    fenced: bool = False
    stale: bool = False
    waiting: str = ""
    last_speed_cmd: float = -math.inf
    commands: int = 0
    last_command_wall: float = -math.inf
    last_fresh_wall: float = -math.inf
    rows: dict = field(default_factory=dict)
    conn: Any = None  # the link the vehicle was last heard on


class _Theta:
    """The newest ``(theta, thetadot, t_sent, t_received)`` from each agent, estimated by the
    communication model's rule."""

    def __init__(self, comm: Communication):
        self.comm = comm
        self.held: dict[int, tuple[float, float, float, float]] = {}
        self.received = 0

    def put(self, m: ThetaMessage, t_received: float) -> None:
        old = self.held.get(m.agent)
        if old is not None and m.t_sent < old[2]:
            return  # older than the one held
        self.held[m.agent] = (m.theta, m.thetadot, m.t_sent, t_received)

    def known(self, t: float, neighbours) -> dict[int, float]:
        out = {}
        for j in neighbours:
            h = self.held.get(j)
            if h is None or t - h[3] > self.comm.timeout:
                continue
            theta, rate, sent, _ = h
            out[j] = theta + rate * (t - sent) if self.comm.estimator == "extrapolate" else theta
        return out


class _Stop:
    def __init__(self):
        self.flag = False
        self.why = ""

    def __call__(self, signum, frame):
        self.flag, self.why = True, signal.Signals(signum).name


def _say(events: list[str], text: str) -> None:
    events.append(text)
    print(f"fly: {text}", file=sys.stderr, flush=True)


def fly(scenario, options: FlyOptions) -> dict[str, Any]:
    """Fly ``scenario``'s agents over the link (see the module's notes); returns the summary."""
    from coopgvf.scenario.environment import ControlSpec, OriginSpec

    o = options
    system = scenario.build_system()
    n = system.n_agents
    dim = system.dim
    control = scenario.control or ControlSpec()
    origin = scenario.origin or OriginSpec()
    frame = LocalFrame(origin.latitude, origin.longitude, origin.altitude)
    rate = float(control.rate)
    mine = tuple(range(1, n + 1)) if o.agents is None else o.agents
    kinds = {}
    for a in mine:
        if not 1 <= a <= n:
            raise CoopGVFError(f"--agent must be 1..{n} (the scenario's agents), got {a}")
        model = scenario.agents[a - 1].model
        if model not in FIXED_WING_MODELS + KINEMATIC_MODELS:
            raise CoopGVFError(
                f"agents.{a - 1}.model: fly guides fixed-wing aircraft (model = \"jsbsim\" or "
                "\"fixed-wing\"), multirotors (\"integrator\") and rovers (\"unicycle\"), got "
                f"{model!r}")
        kinds[a] = "fixed-wing" if model in FIXED_WING_MODELS else model
    if len({k == "fixed-wing" for k in kinds.values()}) > 1:
        raise CoopGVFError("agents.model: one fly guides either fixed-wing aircraft or kinematic "
                           "vehicles (integrator, unicycle), not both: run one fly for each "
                           "(--agent N)")
    fixed = "fixed-wing" in kinds.values()
    if fixed and dim != 3:
        raise CoopGVFError(f"fly guides fixed-wing aircraft in 3-D; {scenario.name!r} is "
                           f"{dim}-D")
    t_end = float(scenario.t_end if o.duration is None else o.duration)
    if not (math.isfinite(t_end) and t_end > 0):
        raise CoopGVFError(f"--duration must be > 0 s, got {o.duration!r}")
    if not o.telemetry_timeout > 0 or not o.wait > 0:
        raise CoopGVFError("--telemetry-timeout and --wait must be > 0 s, got "
                           f"{o.telemetry_timeout!r} and {o.wait!r}")
    spec = scenario.communication
    comm = spec.build() if spec is not None else Communication()
    link_rate = comm.rate if comm.rate is not None else THETA_RATE
    theta_every = max(1, round(rate / link_rate))
    safety = scenario.safety
    sysids = {a: _system_id(scenario, a) for a in mine}
    if len(set(sysids.values())) != len(sysids):
        raise CoopGVFError(f"agents.system_id: two agents share a MAVLink system id ({sysids})")
    vehicles = {a: _Vehicle(a, Controller.from_system(system, a, rate=rate),
                            WindEstimator(5.0), sysids[a], kinds[a]) for a in mine}
    by_sysid = {v.sysid: v for v in vehicles.values()}
    headings = getattr(system, "headings", None)
    for a, v in vehicles.items():  # compile the guidance now, not at the first tick
        x0 = [float(c) for c in system.positions[a - 1]]
        own = x0 if v.kind == "integrator" else [*x0, float(headings[a - 1])]
        v.ctrl.command(0.0, own, system.kinematics.initial_state(), {})
        v.ctrl.reset()
    vp = {a: _model(system, a) for a in mine}
    times = np.arange(math.floor(t_end * rate + 1e-9) + 1) / rate
    target = TargetTicks(system, times)
    every_out = max(1, round(scenario.output_interval() * rate))
    thetas = _Theta(comm)
    events: list[str] = []
    latencies: list[float] = []
    if o.out is not None:
        from coopgvf.outputs.run_data import prepare_output

        prepare_output(o.out, force=o.force)
    conns = []
    try:
        for url in o.urls:
            conns.append(open_link(url, source_system=o.source_system,
                                   source_component=o.source_component))
    except BaseException:
        for c in conns:
            c.close()
        raise
    stop = _Stop()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    from coopgvf.flight.link import mavutil

    ml = mavutil().mavlink
    readers = [Receiver(c, limit=64) for c in conns]
    status = "success"
    wall0 = time.monotonic()
    try:
        _wait_heard(conns, o, by_sysid)
        last_heard = time.monotonic()
        while not stop.flag:
            # read everything that has arrived, then tick on each vehicle's newest position:
            # a backlog never turns into late commands
            fresh: dict[int, _Vehicle] = {}
            for conn, reader in zip(conns, readers, strict=True):
                for msg in reader.poll(0.05 / len(conns)):
                    v = _take(msg, by_sysid, vehicles, thetas, events, ml)
                    if v is not None:
                        v.conn = conn
                        last_heard = time.monotonic()
                        if v.raw:
                            fresh[v.agent] = v
            now = time.monotonic()
            for v in fresh.values():
                if not v.raw:
                    continue
                # the positions the next ticks need (each tick runs on its own), the newest last
                start = float(times[min(v.tick, len(times) - 1)]) - 1e-6
                pending = [r for r in v.raw[:-1] if r[0] >= start] + [v.raw[-1]]
                v.raw = []
                track = _track(frame, pending)
                t_v, wall_rx = track[-1][0], track[-1][3]
                v.pos = track[-1]
                v.geo = pending[-1][1:3]
                v.last_fresh_wall = wall_rx
                if v.stale:
                    v.stale = False
                    _say(events, f"agent {v.agent}: telemetry back at t = {t_v:.2f} s")
                if v.heartbeat is not None and not v.refused and (
                        v.airspeed is not None if v.kind == "fixed-wing" else
                        v.attitude or v.kind == "integrator"):
                    _ticks(conns, ml, v, vp[v.agent], times, target, thetas, theta_every,
                           every_out, safety, o, events, latencies, frame, dim, track)
            done = [v.tick >= len(times) or bool(v.refused) for v in vehicles.values()]
            if all(done) or (any(done) and all(d or v.stale for d, v in
                                               zip(done, vehicles.values(), strict=True))):
                break  # every vehicle still heard has flown the duration
            if now - last_heard > o.wait:
                _say(events, f"nothing heard for {o.wait:g} s: stopping")
                status = "lost"
                break
            _check_fresh(vehicles, now, o, events)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for c in conns:
            c.close()
    if stop.flag:
        status = "interrupted"
        _say(events, f"{stop.why}: stopped commanding")
    wall = time.monotonic() - wall0
    return _write(scenario, system, vehicles, mine, frame, control, rate, target, times,
                  every_out, events, latencies, status, wall, o, comm, thetas, fixed)


def _take(msg, by_sysid, vehicles, thetas: _Theta, events, ml) -> _Vehicle | None:
    """Take one message in; the vehicle it came from (None: not one of ours)."""
    kind = msg.get_type()
    if kind == "BAD_DATA":
        return None
    if kind == "DEBUG_FLOAT_ARRAY":
        try:
            m = decode(msg)
        except ThetaMessageError as err:
            _say(events, f"ignored a theta message: {err}")
            return None
        if m is not None and m.agent not in vehicles:
            thetas.received += 1
            thetas.put(m, max((v.pos[0] for v in vehicles.values() if v.pos is not None),
                              default=0.0))
        return None
    v = by_sysid.get(msg.get_srcSystem())
    if v is None or msg.get_srcComponent() != 1:
        return None
    if kind == "HEARTBEAT":
        if v.modes is None and not v.refused:
            v.modes = modes_of(int(msg.autopilot), int(msg.type))
            why = _mismatch(v, msg)
            if why:
                v.refused = why
                _say(events, f"agent {v.agent}: {why}; it is never commanded")
        if v.refused:
            return v
        v.heartbeat = msg
        guided = v.modes.guided
        v.mode = v.modes.name(msg.custom_mode)
        v.armed = bool(msg.base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED)
        if v.mode == guided and v.armed and not v.engaged_once:
            v.engaged_once = True
            _say(events, f"agent {v.agent}: armed and {guided}, guidance on")
        elif v.engaged_once and v.mode != guided and not v.fenced and v.waiting != "left":
            v.waiting = "left"
            _say(events, f"agent {v.agent}: left {guided} for {v.mode}; no more guidance")
    elif kind == "ATTITUDE":
        v.roll, v.pitch, v.yaw_ned = msg.roll, msg.pitch, msg.yaw
        v.attitude = True
    elif kind == "VFR_HUD":
        v.airspeed = float(msg.airspeed)
    elif kind == "GLOBAL_POSITION_INT":
        t_v = msg.time_boot_ms / 1000.0
        newest = v.raw[-1][0] if v.raw else v.pos[0] if v.pos is not None else -1.0
        if t_v > newest:
            v.raw.append((t_v, msg.lat * 1e-7, msg.lon * 1e-7, msg.alt / 1000.0,
                          msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0, time.monotonic()))
    return v


def _track(frame: LocalFrame, pending: list) -> list:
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


def _mismatch(v: _Vehicle, heartbeat) -> str:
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


def _model(system, agent: int):
    """Agent ``agent``'s vehicle model (a plain integrator in a system without models)."""
    models = getattr(system, "vehicles", None)
    if models is None:
        from coopgvf.model.vehicles import IntegratorModel

        return IntegratorModel()
    return models[agent - 1]


def _system_id(scenario, agent: int) -> int:
    sid = scenario.agents[agent - 1].system_id
    return int(sid) if sid is not None else agent


def _vehicle_time(v: _Vehicle) -> float:
    """The vehicle clock: the time of its newest position."""
    if v.pos is None:
        return 0.0
    return v.pos[0]


def _wait_heard(conns, o: FlyOptions, by_sysid: dict[int, _Vehicle]) -> None:
    deadline = time.monotonic() + o.wait
    while time.monotonic() < deadline:
        for conn in conns:
            msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1 / len(conns))
            if msg is not None and msg.get_srcSystem() in by_sysid and \
                    msg.get_srcComponent() == 1:
                return
    ids = ", ".join(str(s) for s in sorted(by_sysid))
    raise LinkError(f"no vehicle heard on {', '.join(o.urls)} within {o.wait:g} s (HEARTBEAT "
                    f"from system id {ids}, component 1)")


def _check_fresh(vehicles, now: float, o: FlyOptions, events) -> None:
    for v in vehicles.values():
        if v.pos is not None and not v.stale and now - v.last_fresh_wall > o.telemetry_timeout:
            v.stale = True
            _say(events, f"agent {v.agent}: no position for {o.telemetry_timeout:g} s; "
                         "not commanded until it is heard again")


def _ticks(conns, ml, v: _Vehicle, vehicle, times, target, thetas: _Theta, theta_every,
           every_out, safety, o: FlyOptions, events, latencies, frame, dim: int,
           track) -> None:
    """Run the ticks of ``v`` that its newest position has reached, each on the first
    position of ``track`` (``(t, position, velocity, wall)``, oldest first) at or after its
    time; command after the last."""
    t_v, pos, vel, _ = v.pos
    heading = math.pi / 2 - v.yaw_ned
    ctrl = v.ctrl
    fixed = v.kind == "fixed-wing"
    w = None
    if fixed:
        # the wind estimate takes each new batch of positions once, at the newest
        w = v.wind.update(vel, v.airspeed, heading, max(t_v - v.wind_t, 0.0)
                          if v.wind_t is not None else 1.0 / ctrl.rate)
        v.wind_t = t_v
    ran = None
    tick_wall = time.monotonic()
    last = len(times) - 1
    j = 0
    while v.tick <= last and times[v.tick] <= t_v + 1e-6:
        tick_wall = time.monotonic()
        n = v.tick
        t = float(times[n])
        while track[j][0] < t - 1e-6:
            j += 1
        t_p, pos, vel, _ = track[j]
        if fixed:
            chi = math.atan2(vel[1], vel[0])
            own = [*pos, chi]
        elif v.kind == "unicycle":
            own = [float(pos[0]), float(pos[1]), heading]
        else:
            own = [float(c) for c in pos[:dim]]
        state = (target.zeta[n], target.zetadot[n], target.zetaddot[n])
        known = thetas.known(t, ctrl.neighbours)
        theta_before = ctrl.theta
        cmd = ctrl.command(t, own, state, known)
        sent = cmd.thetadot
        if thetas.comm.thetadot == "guidance":
            sent = cmd.thetadot - ctrl.coupling(theta_before, known)
        m = ThetaMessage(v.agent, theta_before, sent, t)
        thetas.put(m, t)  # the agents of this process know each other at every tick
        if n % theta_every == 0:
            packet = encode(m)
            for c in conns:
                c.mav.send(packet)
        v.tick += 1
        is_last = v.tick > last or times[v.tick] > t_v + 1e-6
        record = n % every_out == 0 and t_p - t <= 1.0 / ctrl.rate + 1e-6
        if record or is_last:
            if fixed:
                air, roll, climb = _air(cmd, vehicle, chi, heading, vel, w)
                out = (air, roll, climb)
                rec = (cmd.speed, air, roll, cmd.turn_rate, climb)
            else:
                out = _setpoint(cmd, vehicle, v.kind, heading, dim)
                rec = (float(np.linalg.norm(out[0])), out[1])
            if record:
                # only with a position of its time (within a tick): a tick whose position
                # was lost runs on the next one, which is not its own
                v.rows[n // every_out] = (t, pos, vel, theta_before,
                                          w.copy() if w is not None else None, v.airspeed,
                                          v.roll, v.pitch, heading, rec)
            ran = (t, out)
    if ran is None:
        return
    t, out = ran
    conn = v.conn
    if safety is not None and not v.fenced:
        why = safety.breach(v.pos[1])
        if why:
            v.fenced = True
            mode = v.modes.rtl if safety.action == "rtl" else v.modes.loiter
            conn.mav.command_long_send(v.sysid, 1, ml.MAV_CMD_DO_SET_MODE, 0,
                                       ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                       *v.modes.request(mode), 0, 0, 0, 0)
            _say(events, f"agent {v.agent}: {why} at t = {t:.2f} s; {mode} requested, no more "
                         "guidance")
    ready = v.armed and v.mode == v.modes.guided and not v.stale and not v.fenced
    if not ready:
        _engage_or_wait(conn, ml, v, o, events, frame, t)
        return
    if fixed:
        air, roll, climb = out
        gamma = math.asin(min(max(climb / max(air, 1.0), -0.5), 0.5))
        conn.mav.set_attitude_target_send(round(t * 1000) % 2**32, v.sysid, 1, TYPE_MASK,
                                          quaternion(-roll, gamma, v.yaw_ned), 0.0, 0.0, 0.0,
                                          0.0)
        if t - v.last_speed_cmd >= _SPEED_EVERY - 1e-9:
            conn.mav.command_long_send(v.sysid, 1, ml.MAV_CMD_DO_CHANGE_SPEED, 0, 0, air, -1,
                                       0, 0, 0, 0)
            v.last_speed_cmd = t
    else:
        _send_velocity(conn, ml, v, frame, t, *out)
    done = time.monotonic()
    latencies.append(done - tick_wall)
    v.commands += 1
    v.last_command_wall = done


def _setpoint(cmd, vehicle, kind: str, heading: float, dim: int) -> tuple[np.ndarray, float | None]:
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


def _send_velocity(conn, ml, v: _Vehicle, frame, t: float, velocity, turn_rate) -> None:
    """``SET_POSITION_TARGET_LOCAL_NED`` of a velocity in ``{I}`` (ENU at the origin): turned
    into the NED axes at the vehicle, the turn rate (counter-clockwise, about up) into a yaw
    rate (clockwise, about down)."""
    lat, lon = v.geo
    e, n, u = frame.enu_to_local_vector(lat, lon, velocity)
    mask = VELOCITY_MASK if turn_rate is None else VELOCITY_YAW_RATE_MASK
    conn.mav.set_position_target_local_ned_send(
        round(t * 1000) % 2**32, v.sysid, 1, ml.MAV_FRAME_LOCAL_NED, mask, 0.0, 0.0, 0.0,
        float(n), float(e), float(-u), 0.0, 0.0, 0.0, 0.0,
        0.0 if turn_rate is None else -float(turn_rate))


def _air(cmd, vehicle, chi: float, heading: float, vel, w) -> tuple[float, float, float]:
    """``(airspeed, roll, climb rate)`` of a command through the wind triangle, clamped to the
    vehicle's limits (roll positive into a counter-clockwise turn)."""
    c_max = vehicle.climb_rate_max if vehicle.climb_rate_max is not None else math.inf
    climb = min(max(cmd.climb_rate, -c_max), c_max)
    v_hi = vehicle.v_max if vehicle.v_max is not None else math.inf
    air, roll = command_in_wind(cmd.speed, climb, cmd.turn_rate, chi, heading, vel, w,
                                v_min=vehicle.v_min, v_max=v_hi, bank_max=vehicle.bank_max,
                                gravity=vehicle.gravity)
    return air, roll, climb


def _engage_or_wait(conn, ml, v: _Vehicle, o: FlyOptions, events, frame, t: float) -> None:
    if v.fenced or v.stale or v.waiting == "left":
        return
    guided = v.modes.guided
    if not v.armed:
        why = "to be armed (fly never arms a vehicle)"
    elif o.engage and not v.engaged_once:
        now = time.monotonic()
        stream_ok = True
        if v.modes.px4:  # PX4 takes OFFBOARD only while setpoints stream (> 2 Hz): hold still
            _send_velocity(conn, ml, v, frame, t, np.zeros(3),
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
        _say(events, f"agent {v.agent}: waiting {why}")


def _write(scenario, system, vehicles, mine, frame, control, rate, target, times, every_out,
           events, latencies, status, wall, o: FlyOptions, comm, thetas,
           fixed: bool) -> dict[str, Any]:
    rows = sorted(set.intersection(*(set(v.rows) for v in vehicles.values())))
    lat = np.asarray(latencies) * 1e3
    summary: dict[str, Any] = {
        "scenario": scenario.name, "urls": list(o.urls), "agents": list(mine), "status": status,
        "wall_s": wall, "events": events,
        "commands": {str(a): vehicles[a].commands for a in mine},
        "ticks": {str(a): vehicles[a].tick for a in mine},
        "tick_to_send_ms": ({"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)),
                             "n": int(lat.size)} if lat.size else None),
        "last_command_after_last_position_s": {
            str(a): (vehicles[a].last_command_wall - vehicles[a].last_fresh_wall
                     if vehicles[a].commands else None) for a in mine},
        "theta_messages_received_from_link": thetas.received,
        "telemetry_lost": [a for a in mine if vehicles[a].stale],
        "theta_final": {str(a): vehicles[a].ctrl.theta for a in mine},
        "vehicle_time_final_s": {str(a): max(vehicles[a].tick - 1, 0) / rate for a in mine},
    }
    result = None
    if len(rows) >= 2:
        sub = _subsystem(system, mine)
        build = _result_of if fixed else _kinematic_result_of
        result = build(scenario, sub, vehicles, mine, frame, control, rows, target, every_out,
                       status if status != "lost" else "failed", wall)
        result.attrs.update({"method": f"coopgvf fly over MAVLink 2, guidance {control.rate:g} Hz",
                             "vehicle_models": ",".join("mavlink" for _ in mine),
                             "communication_estimator": comm.estimator,
                             "fly_agents": ",".join(str(a) for a in mine)})
        if result.path is not None and result.path.period is not None:
            from coopgvf.engine.flight_measures import flight_metrics

            window = min(60.0, float(result.t[-1]) / 2)
            summary["metrics_last_s"] = window
            summary["metrics"] = flight_metrics(result, window=window)
    if o.out is not None:
        from coopgvf.outputs.run_data import write_results

        out = Path(o.out)
        if result is not None:
            from coopgvf.outputs.export.mcap import write_mcap

            full = {**result.summary(), "fly": summary}
            text = json.dumps(full, indent=2, default=float) + "\n"
            # one commit: results.nc, flight.mcap and the summary with fly's record (listed in
            # the folder's manifest as written, so a later --force may replace them)
            write_results(result, out, scenario_text=scenario.source_text,
                          extra={"summary.json": lambda p: p.write_text(text),
                                 "flight.mcap": lambda p: write_mcap(
                                     result, p, force=True, source="coopgvf fly")})
            summary = full
        else:  # nothing to record (fewer than two ticks): the summary alone, as the run
            from coopgvf.base.output_folder import Commit, FolderLock, release

            summary = {"fly": summary}
            text = json.dumps(summary, indent=2, default=float) + "\n"
            try:
                with FolderLock(out), Commit(out, kind="run") as commit:
                    commit.write("summary.json", lambda p: p.write_text(text))
                    commit.commit()
            finally:
                release(out)
    return summary


def _subsystem(system, mine):
    """Agents ``mine`` (the scenario's numbers) as a plain system of their own, numbered 1..k
    in that order, with the formation's edges between them (no formation when those edges do
    not connect them); the whole system's agents when ``mine`` is all of them."""
    from coopgvf.engine.system import CooperativeSystem
    from coopgvf.errors import GraphError
    from coopgvf.model.formation import Formation

    fm = system.formation
    if len(mine) != system.n_agents and fm is not None:
        number = {a: k + 1 for k, a in enumerate(mine)}
        kept = [(number[i], number[j], d, w) for (i, j), d, w in
                zip(fm.edges, fm.offsets, fm.weights, strict=True)
                if i in number and j in number]
        try:
            fm = Formation(len(mine), [e[:2] for e in kept], [e[2] for e in kept],
                           [e[3] for e in kept] if kept else None)
        except GraphError:
            fm = None
    idx = [a - 1 for a in mine]
    return CooperativeSystem(system.field, system.kinematics, positions=system.positions[idx],
                             thetas=system.thetas[idx], formation=fm, k_c=system.k_c,
                             transform=system.transform)


def _result_of(scenario, system, vehicles, mine, frame, control, rows, target, every_out,
               status, wall):
    rec: dict[str, list] = {k: [] for k in ("t", "x", "theta", "zeta", "w", *SERIES)}
    for k in rows:
        per = [vehicles[a].rows[k] for a in mine]
        t = per[0][0]
        rec["t"].append(t)
        rec["x"].append([p[1] for p in per])
        rec["theta"].append(np.array([p[3] for p in per]))
        rec["zeta"].append(target.zeta[k * every_out])
        rec["w"].append(np.array([p[4] for p in per]))
        rec["heading"].append([math.atan2(p[2][1], p[2][0]) for p in per])
        rec["speed"].append([float(np.linalg.norm(p[2])) for p in per])
        rec["airspeed"].append([p[5] for p in per])
        rec["roll"].append([-p[6] for p in per])
        rec["pitch"].append([p[7] for p in per])
        rec["yaw"].append([p[8] for p in per])
        for j, key in enumerate(("speed_command", "airspeed_command", "roll_command",
                                 "turn_rate_command", "climb_rate_command")):
            rec[key].append(np.array([p[9][j] for p in per]))
    settings = FlightSettings(["mavlink"] * system.n_agents, [0.0] * system.n_agents, frame,
                              rate=control.rate, physics_rate=control.physics_rate)
    return flight_result(system, settings, rec, status, "", wall, scenario.name)


#: Series of a kinematic flight per agent: name -> (units, long name).
KINEMATIC_SERIES: dict[str, tuple[str, str]] = {
    "heading": ("rad", "heading of a rover (from its ATTITUDE yaw), from x (east), "
                       "counter-clockwise, unwrapped; NaN for a multirotor"),
    "speed": ("m/s", "ground speed |I Xdot| (GLOBAL_POSITION_INT)"),
    "speed_command": ("m/s", "speed of the velocity setpoint sent"),
    "turn_rate_command": ("rad/s", "turn rate sent (minus the setpoint's yaw rate); NaN for a "
                                   "multirotor"),
    "latitude": ("degrees_north", "WGS84 geodetic latitude"),
    "longitude": ("degrees_east", "WGS84 longitude"),
    "altitude": ("m", "height above the WGS84 ellipsoid"),
}


def _kinematic_result_of(scenario, system, vehicles, mine, frame, control, rows, target,
                         every_out, status, wall):
    """The result of a flight of multirotors and rovers, as :func:`flight_result` for aircraft:
    the run's arrays from the positions received, and :data:`KINEMATIC_SERIES`."""
    from coopgvf.engine.assemble import build_result

    dim, k_agents = system.dim, system.n_agents
    per_row = [[vehicles[a].rows[k] for a in mine] for k in rows]
    t = np.array([per[0][0] for per in per_row])
    pos3 = np.array([[p[1] for p in per] for per in per_row]).reshape(len(t), k_agents, 3)
    theta = np.array([[p[3] for p in per] for per in per_row]).reshape(len(t), k_agents)
    zeta = np.array([target.zeta[k * every_out] for k in rows]).reshape(len(t), -1)
    y = np.concatenate([zeta, pos3[:, :, :dim].reshape(len(t), -1), theta], axis=1)
    result = build_result(system, t, y, status=status, message="", nfev=0, wall_time=wall,
                          method="mavlink", name=scenario.name)
    rover = np.array([vehicles[a].kind == "unicycle" for a in mine])
    heading = np.array([[p[8] for p in per] for per in per_row]).reshape(len(t), k_agents)
    heading = np.where(rover, np.unwrap(heading, axis=0), np.nan)
    lat, lon, alt = frame.to_geodetic(pos3)
    series = {
        "heading": heading,
        "speed": np.linalg.norm([[p[2] for p in per] for per in per_row], axis=-1),
        "speed_command": np.array([[p[9][0] for p in per] for per in per_row]),
        "turn_rate_command": np.array([[np.nan if p[9][1] is None else p[9][1] for p in per]
                                       for per in per_row]),
        "latitude": np.asarray(lat), "longitude": np.asarray(lon), "altitude": np.asarray(alt)}
    for key, (units, long_name) in KINEMATIC_SERIES.items():
        result.extra[key] = (("time", "agent"), np.asarray(series[key], dtype=float),
                             {"units": units, "long_name": long_name})
    result.attrs.update({"guidance_rate_hz": control.rate,
                         "origin": [frame.latitude, frame.longitude, frame.altitude],
                         "altitude_reference": "WGS84 ellipsoid",
                         "real_time_factor": float(t[-1]) / wall if wall > 0 else math.inf})
    return result
