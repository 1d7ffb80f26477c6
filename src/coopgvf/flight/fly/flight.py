"""``coopgvf fly`` itself: the scenario's vehicles set up, the links opened, and the loop that
reads what arrives, runs each vehicle's ticks on its newest position and stops when the flight
is over, lost or interrupted."""

from __future__ import annotations

import math
import signal
import time
from typing import Any

import numpy as np

from coopgvf.engine.communication import Communication
from coopgvf.engine.jsbsim_flight import TargetTicks
from coopgvf.errors import CoopGVFError
from coopgvf.flight.fly.events import Events, say
from coopgvf.flight.fly.gcs import heartbeat, set_up
from coopgvf.flight.fly.options import FlyOptions
from coopgvf.flight.fly.peers import THETA_RATE, PeerBounds, Thetas
from coopgvf.flight.fly.records import write
from coopgvf.flight.fly.telemetry import check_fresh, take, track_of, wait_heard
from coopgvf.flight.fly.ticks import ticks
from coopgvf.flight.fly.vehicle import FIXED_WING_MODELS, KINEMATIC_MODELS, Vehicle
from coopgvf.flight.gate import Tally
from coopgvf.flight.link import Receiver, open_link
from coopgvf.model.controller import Controller
from coopgvf.model.flight_dynamics.air_data import WindEstimator
from coopgvf.model.geodesy import LocalFrame


class _Stop:
    def __init__(self):
        self.flag = False
        self.why = ""

    def __call__(self, signum, frame):
        self.flag, self.why = True, signal.Signals(signum).name


def fly(scenario, options: FlyOptions) -> dict[str, Any]:
    """Fly ``scenario``'s agents over the link (see the package's notes); returns the summary."""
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
    _check_budget(t_end, rate, system, scenario, o)
    key = None
    if o.signing_key is not None:
        from coopgvf.flight.signing import read_key

        key = read_key(o.signing_key)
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
    vehicles = {a: Vehicle(a, Controller.from_system(system, a, rate=rate),
                           WindEstimator(5.0), sysids[a], kinds[a]) for a in mine}
    by_sysid = {v.sysid: v for v in vehicles.values()}
    headings = getattr(system, "headings", None)
    rate0 = 0.0
    for a, v in vehicles.items():  # compile the guidance now, not at the first tick
        x0 = [float(c) for c in system.positions[a - 1]]
        own = x0 if v.kind == "integrator" else [*x0, float(headings[a - 1])]
        cmd = v.ctrl.command(0.0, own, system.kinematics.initial_state(), {})
        rate0 = max(rate0, abs(float(cmd.thetadot)))
        v.ctrl.reset()
    bounds = PeerBounds.of(system, mine, {a: v.ctrl for a, v in vehicles.items()}, rate0,
                           comm.timeout)
    vp = {a: _model(system, a) for a in mine}
    times = np.arange(math.floor(t_end * rate + 1e-9) + 1) / rate
    target = TargetTicks(system, times)
    every_out = max(1, round(scenario.output_interval() * rate))
    thetas = Thetas(comm)
    events = Events()
    tally = Tally(lambda text: say(events, text))
    latencies: list[float] = []
    if o.out is not None:
        from coopgvf.outputs.run_data import prepare_output

        prepare_output(o.out, force=o.force)
    conns = []
    try:
        for k, url in enumerate(o.urls):
            conns.append(open_link(url, source_system=o.source_system,
                                   source_component=o.source_component))
            if key is not None:
                from coopgvf.flight.signing import sign

                sign(conns[-1], key, lambda why, *_: tally.refuse("link", why, "a packet"),
                     link_id=k)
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
    live = None  # --foxglove: the flight streamed live (coopgvf.flight.live)
    try:
        if o.foxglove is not None:
            from coopgvf.flight.live import LiveStream

            live = LiveStream(o.foxglove, system, scenario.name, mine)
        wait_heard(conns, o, by_sysid, tally)
        last_heard = time.monotonic()
        last_beat = -math.inf
        while not stop.flag:
            if time.monotonic() - last_beat >= 1.0:  # a ground station's heartbeat, 1 Hz
                last_beat = time.monotonic()
                heartbeat(conns, ml)
            # read everything that has arrived, then tick on each vehicle's newest position:
            # a backlog never turns into late commands
            fresh: dict[int, Vehicle] = {}
            for conn, reader in zip(conns, readers, strict=True):
                for msg in reader.poll(0.05 / len(conns)):
                    v = take(msg, by_sysid, vehicles, thetas, events, ml, tally, bounds)
                    if v is not None:
                        v.conn = conn
                        last_heard = time.monotonic()
                        if v.raw:
                            fresh[v.agent] = v
            now = time.monotonic()
            for v in vehicles.values():
                set_up(v, ml, rate, now, events)
            for v in fresh.values():
                if not v.raw:
                    continue
                # the positions the next ticks need (each tick runs on its own), the newest last
                start = float(times[min(v.tick, len(times) - 1)]) - 1e-6
                pending = [r for r in v.raw[:-1] if r[0] >= start] + [v.raw[-1]]
                v.raw = []
                track = track_of(frame, pending)
                t_v, wall_rx = track[-1][0], track[-1][3]
                v.pos = track[-1]
                v.geo = pending[-1][1:3]
                v.last_fresh_wall = wall_rx
                if v.stale:
                    v.stale = False
                    say(events, f"agent {v.agent}: telemetry back at t = {t_v:.2f} s")
                if v.heartbeat is not None and not v.refused and (
                        v.airspeed is not None if v.kind == "fixed-wing" else
                        v.attitude or v.kind == "integrator"):
                    ticks(conns, ml, v, vp[v.agent], times, target, thetas, theta_every,
                          every_out, safety, o, events, latencies, frame, dim, track, tally)
                    if live is not None:
                        live.fly_rows(v, target)
            done = [v.tick >= len(times) or bool(v.refused) for v in vehicles.values()]
            if all(done) or (any(done) and all(d or v.stale for d, v in
                                               zip(done, vehicles.values(), strict=True))):
                break  # every vehicle still heard has flown the duration
            if now - last_heard > o.wait:
                say(events, f"nothing heard for {o.wait:g} s: stopping")
                status = "lost"
                break
            check_fresh(vehicles, now, o, events)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for c in conns:
            c.close()
        if live is not None:
            live.close()
    if stop.flag:
        status = "interrupted"
        say(events, f"{stop.why}: stopped commanding")
    elif status == "success" and tally.total:
        status = "degraded"  # flown to the end, but inputs were refused or commands withheld
    wall = time.monotonic() - wall0
    return write(scenario, system, vehicles, mine, frame, control, rate, target, times,
                 every_out, events, latencies, status, wall, o, comm, thetas, fixed, tally,
                 bounds)


def _check_budget(t_end: float, rate: float, system, scenario, o: FlyOptions) -> None:
    """Refuse a flight whose ticks (the target's state at each, computed before the flight)
    or records (a row every output interval) would not fit the memory budget, as ``t_end``
    is for a simulation (:mod:`coopgvf.base.limits`)."""
    from coopgvf.base.limits import MAX_OUTPUT_SAMPLES, MAX_STORED_NUMBERS

    what = "--duration" if o.duration is not None else "t_end"
    ticks = math.floor(t_end * rate + 1e-9) + 1
    m = system.kinematics.state_size
    interval = scenario.output_interval()
    by_ticks = (MAX_STORED_NUMBERS // (3 * m) - 1) / rate
    by_rows = MAX_OUTPUT_SAMPLES * interval
    longest = f"fly at most {min(by_ticks, by_rows):g} s"
    if t_end > by_ticks:
        raise CoopGVFError(
            f"{what}: {t_end:g} s at control.rate = {rate:g} Hz is {ticks} guidance ticks, "
            f"whose target states ({3 * m} numbers a tick) exceed the memory budget of "
            f"{MAX_STORED_NUMBERS} numbers; {longest}")
    if t_end > by_rows:
        raise CoopGVFError(
            f"{what}: {t_end:g} s recorded every {interval:g} s (the output interval) is "
            f"{t_end / interval:.3g} rows, more than {MAX_OUTPUT_SAMPLES:.0e}; {longest} or "
            "set a larger solver.output_interval")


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
