"""The fixed-rate guidance loop: on-board controllers fly JSBSim aircraft through autopilots.

At each guidance tick (``[control] rate``, 50 Hz by default) every aircraft's
:class:`~coopgvf.model.controller.Controller` — the same code that would run on board — reads what
the aircraft measures (:class:`~coopgvf.model.flight_dynamics.airframe.Measurement`: GNSS position
and ground
velocity, attitude, airspeed), takes its course from the ground velocity, and computes its
command from the target's state and its neighbours' ``theta``: without ``[communication]``
their values at the same tick (each computed at the previous tick: every message arrives,
at once); with it, what the communication model delivers at the ticks
(:class:`~coopgvf.engine.communication.onboard.TickExchange`: rate, delay, loss, estimator,
timeout, topology). The wind triangle
(:mod:`coopgvf.model.flight_dynamics.air_data`) turns the command into an airspeed and a roll with
the aircraft's own wind
estimate, and the command is held until the next tick; JSBSim and the autopilot
(:mod:`coopgvf.model.flight_dynamics.autopilot`) run at ``[control] physics_rate`` (120 Hz). A tick
falls on the first
JSBSim step at or after its time (at most one JSBSim step late), and ``theta`` advances by
``thetadot / rate`` per tick, as the controller does on board.

The target's state ``zeta(t)`` is its kinematics integrated once before the flight
(``solve_ivp``, DOP853, ``rtol = 1e-10``), as in the simulator.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from coopgvf.engine.assemble import build_result
from coopgvf.engine.communication.config import Communication
from coopgvf.engine.communication.log import CommunicationLog
from coopgvf.engine.communication.onboard import TickExchange
from coopgvf.engine.result import SimulationResult
from coopgvf.engine.system import CooperativeSystem
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.errors import CoopGVFError
from coopgvf.model.aviation import (
    CLOCKWISE_TURN,
    FROM_NORTH_CLOCKWISE,
    NOSE_UP,
    RIGHT_WING_DOWN,
    from_north_clockwise,
)
from coopgvf.model.controller import Controller, target_rate
from coopgvf.model.flight_dynamics.air_data import WindEstimator, air_velocity, command_in_wind
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot, AutopilotGains
from coopgvf.model.geodesy import LocalFrame

__all__ = [
    "FlightSettings",
    "TargetTicks",
    "flight_result",
    "make_aircraft",
    "simulate_flight",
    "simulate_flight_with_log",
]

#: Series recorded per agent at every output sample: name -> (units, long name, convention).
#: The angles are in aviation's conventions (:mod:`coopgvf.model.aviation`), the
#: ``convention`` attribute of each saying which; the recorders hold them in ``{I}``'s
#: (:data:`TO_AVIATION` converts them once, in :func:`flight_result`).
SERIES: dict[str, tuple[str, str, str | None]] = {
    "heading": ("rad", "course of the ground velocity, from north, clockwise",
                FROM_NORTH_CLOCKWISE),
    "speed": ("m/s", "ground speed |I Xdot|", None),
    "airspeed": ("m/s", "true airspeed", None),
    "roll": ("rad", "roll angle, positive right wing down (JSBSim's phi, MAVLink's "
                    "ATTITUDE.roll), as roll_command", RIGHT_WING_DOWN),
    "pitch": ("rad", "pitch angle, positive nose up", NOSE_UP),
    "yaw": ("rad", "heading of the nose, from north, clockwise", FROM_NORTH_CLOCKWISE),
    "speed_command": ("m/s", "the guidance's speed command (airspeed in calm air)", None),
    "airspeed_command": ("m/s", "airspeed commanded to the autopilot (wind triangle)", None),
    "roll_command": ("rad", "roll commanded to the autopilot, positive right wing down (a "
                            "right turn)", RIGHT_WING_DOWN),
    "turn_rate_command": ("rad/s", "the guidance's course-rate command, positive clockwise "
                                   "seen from above (a right turn; minus the field's omega)",
                          CLOCKWISE_TURN),
    "climb_rate_command": ("m/s", "the guidance's climb-rate command", None),
    "latitude": ("degrees_north", "WGS84 geodetic latitude", None),
    "longitude": ("degrees_east", "WGS84 longitude", None),
    "altitude": ("m", "height above the WGS84 ellipsoid", None),
}

#: The series recorded in ``{I}``'s conventions (the roll and its command positive into a
#: counter-clockwise turn, headings from east counter-clockwise, the turn rate the field's
#: omega) and how :func:`flight_result` turns each into aviation's.
TO_AVIATION = {
    "heading": from_north_clockwise,
    "yaw": from_north_clockwise,
    "roll": np.negative,
    "roll_command": np.negative,
    "turn_rate_command": np.negative,
}


class FlightSettings:
    """Everything besides the system that a flight needs (from the scenario's sections).

    Parameters
    ----------
    aircraft : sequence of str
        One JSBSim model per agent.
    initial_speeds : sequence of float
        Trimmed airspeed of each agent at ``t = 0``, m/s.
    origin : LocalFrame
    rate, physics_rate : float
        Guidance and JSBSim rates, Hz.
    wind : array_like, shape (3,)
        Steady wind in ``{I}``, m/s.
    turbulence : str
    seed : int
    gains : AutopilotGains, optional
    wind_tau : float
        Time constant of the wind estimate's filter, s (0.3 s: faster than the airspeed
        and climb loops, so that the wind triangle follows the gusts they can act on;
        docs/real-dynamics.md).
    communication : Communication, optional
        How the neighbours' ``theta`` reach each controller (at the guidance ticks; its
        broadcast period a whole number of ticks); None: at once, at every tick.
    """

    def __init__(self, aircraft, initial_speeds, origin: LocalFrame, *, rate: float = 50.0,
                 physics_rate: float = 120.0, wind=(0.0, 0.0, 0.0), turbulence: str = "none",
                 seed: int = 0, gains: AutopilotGains | None = None, wind_tau: float = 0.3,
                 communication: Communication | None = None):
        self.aircraft = tuple(aircraft)
        self.initial_speeds = tuple(float(v) for v in initial_speeds)
        self.origin = origin
        self.rate, self.physics_rate = float(rate), float(physics_rate)
        self.wind = np.asarray(wind, dtype=float)
        self.turbulence, self.seed = turbulence, int(seed)
        self.gains = gains if gains is not None else AutopilotGains()
        self.wind_tau = float(wind_tau)
        self.communication = communication


def _tick_steps(t_end: float, dt: float, rate: float) -> np.ndarray:
    """The JSBSim steps at which the guidance ticks: the first step at or after each
    ``n / rate``."""
    n = np.arange(math.floor(t_end * rate + 1e-9) + 1)
    return np.unique(np.ceil(n / rate / dt - 1e-6).astype(np.int64))


class TargetTicks:
    """The target's motion integrated once (``solve_ivp``, DOP853, ``rtol = 1e-10``), and
    ``(zeta, zetadot, zetaddot)`` at the guidance ticks, computed once for all agents: the
    rate from the target's kinematics, the second derivative by second-order differences of
    the rate between ticks (what an on-board estimator of a measured target would give)."""

    def __init__(self, system: CooperativeSystem, times: np.ndarray):
        kin = system.kinematics
        rate = target_rate(kin)
        t_end = float(times[-1])
        sol = solve_ivp(lambda t, z: rate(t, z), (0.0, t_end + 1.0), kin.initial_state(),
                        method="DOP853", rtol=1e-10, atol=1e-10, dense_output=True)
        if not sol.success:
            raise CoopGVFError(f"the target's motion could not be integrated: {sol.message}")
        self.at = sol.sol
        self.zeta = np.ascontiguousarray(sol.sol(times).T)
        self.zetadot = np.array([rate(t, z) for t, z in zip(times, self.zeta, strict=True)],
                                dtype=float)
        if len(times) > 2:
            self.zetaddot = np.gradient(self.zetadot, times, axis=0, edge_order=2)
        else:
            self.zetaddot = np.zeros_like(self.zetadot)


def simulate_flight(system: VehicleSystem, settings: FlightSettings, t_end: float, *,
        output_interval: float = 0.1, name: str = "",
        progress: Callable[[float], None] | None = None,
        recorder: Callable[[float, list[JSBSimAircraft]], None] | None = None
        ) -> SimulationResult:
    """Fly ``system``'s agents on JSBSim for ``t_end`` seconds (see
    :func:`simulate_flight_with_log`,
    which also returns the message log of ``settings.communication``)."""
    return simulate_flight_with_log(system, settings, t_end, output_interval=output_interval,
                                    name=name,
                        progress=progress, recorder=recorder)[0]


def simulate_flight_with_log(system: VehicleSystem, settings: FlightSettings, t_end: float, *,
                 output_interval: float = 0.1, name: str = "",
                 progress: Callable[[float], None] | None = None,
                 recorder: Callable[[float, list[JSBSimAircraft]], None] | None = None
                 ) -> tuple[SimulationResult, CommunicationLog | None]:
    """Fly ``system``'s agents on JSBSim for ``t_end`` seconds.

    Parameters
    ----------
    system : VehicleSystem
        The problem; each agent's vehicle is the fixed-wing model of its guidance, and its
        position and heading (course) the start of its aircraft.
    settings : FlightSettings
    t_end : float
        Seconds of flight.
    output_interval : float
        Sampling of the stored results, s (a whole number of JSBSim steps, rounded).
    progress : callable, optional
        Called with the flown time after every guidance tick.
    recorder : callable, optional
        Called with ``(t, aircraft)`` at every output sample (tests read JSBSim's truth).

    Returns
    -------
    result : SimulationResult
        The usual arrays, and in ``extra`` the series of :data:`SERIES` plus
        ``wind_estimate (time, agent, axis)``; ``attrs`` holds the settings, the real-time
        factor and, for a closed path, ``theta_period`` (as every run); with
        ``settings.communication``, its settings (``communication_*``) and message counts
        (``messages_*``), as a run of :mod:`coopgvf.engine.communication`.
    log : CommunicationLog or None
        Every message (None without ``settings.communication``).
    """
    n_agents = system.n_agents
    if system.dim != 3:
        raise CoopGVFError(f"JSBSim aircraft fly in 3-D; the problem is {system.dim}-D")
    s = settings
    wall0 = _time.perf_counter()
    ctrls = [Controller.from_system(system, i + 1, rate=s.rate) for i in range(n_agents)]
    exchange = (TickExchange(system, s.communication, 1.0 / s.rate)
                if s.communication is not None else None)
    planes: list[JSBSimAircraft] = []
    try:
        for i in range(n_agents):
            planes.append(make_aircraft(system, s, i))
        result = _loop(system, s, ctrls, planes, t_end, output_interval, name,
                       progress, recorder, wall0, exchange)
    finally:
        for p in planes:
            p.close()
    if exchange is None:
        return result, None
    log = exchange.log()
    result.attrs.update({f"communication_{k}": v for k, v in log.settings.items()})
    result.attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return result, log


def _loop(system, s, ctrls, planes, t_end, output_interval, name, progress,
          recorder, wall0, exchange) -> SimulationResult:
    n_agents = system.n_agents
    aps = [Autopilot(p, s.gains) for p in planes]
    winds = [WindEstimator(s.wind_tau) for _ in planes]
    vehicles = system.vehicles
    dt = planes[0].dt
    n_steps = round(t_end / dt)
    every = max(1, round(output_interval / dt))
    tick = 1.0 / s.rate
    ticks = _tick_steps(t_end, dt, s.rate)
    ticks = ticks[ticks <= n_steps]
    target = TargetTicks(system, ticks * dt)
    n_tick = 0
    thetas = np.array([c.theta for c in ctrls])
    # (roll JSBSim sign, climb rate, airspeed, estimated vertical wind)
    held = [(0.0, 0.0, p.trim_airspeed, 0.0) for p in planes]
    rec: dict[str, list] = {k: [] for k in ("t", "x", "theta", "zeta", "w", *SERIES)}
    cmd_rec = np.full((n_agents, 5), np.nan)  # speed, airspeed, roll, omega, climb
    w_est = np.zeros((n_agents, 3))
    status, message = "success", ""
    gravity = [v.gravity for v in vehicles]
    bank = [v.bank_max for v in vehicles]
    # with [communication]: the rate each agent's next message carries (None: not yet known)
    rates = None
    total_rate = exchange is not None and exchange.comm.thetadot == "total"
    v_lo = [v.v_min for v in vehicles]
    v_hi = [v.v_max if v.v_max is not None else math.inf for v in vehicles]
    # bound once: the physics step below runs 120 times a second for every aircraft
    controls = [p.controls for p in planes]
    updates = [a.update for a in aps]
    attitudes = [p.attitude for p in planes]
    steps = [p.step for p in planes]
    k = 0
    try:
        for k in range(n_steps + 1):
            t = k * dt
            meas = None
            is_tick = n_tick < len(ticks) and k == ticks[n_tick]
            if is_tick or k % every == 0:
                meas = [p.measure() for p in planes]
            if is_tick:
                zeta = target.zeta[n_tick]
                state = (zeta, target.zetadot[n_tick], target.zetaddot[n_tick])
                if exchange is None:  # every neighbour's theta of this tick
                    known = {i + 1: float(thetas[i]) for i in range(n_agents)}
                    heard = [known] * n_agents
                else:
                    if rates is None:  # the first message: the path-following rate
                        rates = np.array([
                            c.evaluate(t, [*m.position, math.atan2(m.velocity[1],
                                                                    m.velocity[0])],
                                       c.theta, state).thetadot
                            for c, m in zip(ctrls, meas, strict=True)])
                    heard = exchange.exchange(t, thetas, rates)
                new = np.empty(n_agents)
                for i, (c, m) in enumerate(zip(ctrls, meas, strict=True)):
                    v = m.velocity
                    chi = math.atan2(v[1], v[0])
                    theta_i = c.theta
                    cmd = c.command(t, [*m.position, chi], state, heard[i])
                    new[i] = cmd.theta
                    if rates is not None:  # what the next message carries
                        rates[i] = cmd.thetadot if total_rate else \
                            cmd.thetadot - c.coupling(theta_i, heard[i])
                    w = winds[i].update_air(v, air_velocity(m.airspeed, m.alpha, m.beta,
                                                            m.roll, m.pitch, m.heading), tick)
                    w_est[i] = w
                    climb = cmd.climb_rate
                    air, roll = command_in_wind(cmd.speed, climb, cmd.turn_rate, chi,
                                                m.heading, v, w, v_min=v_lo[i], v_max=v_hi[i],
                                                bank_max=bank[i], gravity=gravity[i])
                    held[i] = (-roll, climb, air, float(w[2]))
                    cmd_rec[i] = (cmd.speed, air, roll, cmd.turn_rate, climb)
                thetas = new
                n_tick += 1
                if progress is not None:
                    progress(min(t, t_end))
            if k % every == 0:
                _record(rec, t, meas, zeta if is_tick else target.at(t), thetas, cmd_rec,
                        w_est)
                if recorder is not None:
                    recorder(t, planes)
            if k == n_steps:
                break
            for control, update, attitude, step, (roll, climb, air, w_up) in zip(
                    controls, updates, attitudes, steps, held, strict=True):
                control(*update(attitude(), roll, climb, air, w_up))
                step()
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {k * dt:.3f} s"
    wall = _time.perf_counter() - wall0
    return flight_result(system, s, rec, status, message, wall, name)


def _record(rec, t, meas, zeta, thetas, cmd_rec, w_est) -> None:
    rec["t"].append(t)
    rec["x"].append([m.position for m in meas])
    rec["theta"].append(thetas.copy())
    rec["zeta"].append(np.asarray(zeta, dtype=float))
    rec["w"].append(w_est.copy())
    rec["heading"].append([math.atan2(m.velocity[1], m.velocity[0]) for m in meas])
    rec["speed"].append([float(np.linalg.norm(m.velocity)) for m in meas])
    rec["airspeed"].append([m.airspeed for m in meas])
    rec["roll"].append([-m.roll for m in meas])  # {I}'s sign (TO_AVIATION turns it back)
    rec["pitch"].append([m.pitch for m in meas])
    rec["yaw"].append([m.heading for m in meas])
    for j, key in enumerate(("speed_command", "airspeed_command", "roll_command",
                             "turn_rate_command", "climb_rate_command")):
        rec[key].append(cmd_rec[:, j].copy())


def flight_result(system, s: FlightSettings, rec, status, message, wall,
                  name) -> SimulationResult:
    """The :class:`~coopgvf.engine.result.SimulationResult` of a flight from its recorded samples
    ``rec`` (time, positions, theta, the target's state and the :data:`SERIES`); shared by
    the JSBSim loop and ``coopgvf fly``."""
    t = np.asarray(rec["t"], dtype=float)
    x = np.asarray(rec["x"], dtype=float).reshape(len(t), system.n_agents, 3)
    theta = np.asarray(rec["theta"], dtype=float).reshape(len(t), system.n_agents)
    zeta = np.asarray(rec["zeta"], dtype=float).reshape(len(t), -1)
    y = np.concatenate([zeta, x.reshape(len(t), -1), theta], axis=1)
    plain = CooperativeSystem(system.field, system.kinematics, positions=system.positions,
                              thetas=system.thetas, formation=system.formation, k_c=system.k_c,
                              transform=system.transform)
    result = build_result(plain, t, y, status=status, message=message, nfev=0, wall_time=wall,
                          method=f"jsbsim {s.physics_rate:g} Hz, guidance {s.rate:g} Hz",
                          name=name)
    lat, lon, alt = s.origin.to_geodetic(x)
    series = {k: np.asarray(rec[k], dtype=float).reshape(len(t), -1) for k in SERIES
              if k not in ("latitude", "longitude", "altitude")}
    for key, convert in TO_AVIATION.items():
        series[key] = np.asarray(convert(series[key]), dtype=float)
    series.update(latitude=np.asarray(lat), longitude=np.asarray(lon), altitude=np.asarray(alt))
    for key, (units, long_name, convention) in SERIES.items():
        attrs = {"units": units, "long_name": long_name}
        if convention is not None:
            attrs["convention"] = convention
        result.extra[key] = (("time", "agent"), series[key], attrs)
    result.extra["wind_estimate"] = (("time", "agent", "axis"),
                                     np.asarray(rec["w"], dtype=float).reshape(len(t), -1, 3),
                                     {"units": "m/s", "long_name": "the aircraft's own wind "
                                      "estimate in {I} (ground velocity minus air velocity, "
                                      "filtered)"})
    flown = float(t[-1]) if len(t) else 0.0
    result.attrs.update({
        "vehicle_models": ",".join("jsbsim" for _ in range(system.n_agents)),
        "aircraft": ",".join(s.aircraft),
        "guidance_rate_hz": s.rate,
        "physics_rate_hz": s.physics_rate,
        "wind": [float(w) for w in s.wind],
        "turbulence": s.turbulence,
        "turbulence_seed": s.seed,
        "origin": [s.origin.latitude, s.origin.longitude, s.origin.altitude],
        "altitude_reference": "WGS84 ellipsoid",
        "real_time_factor": flown / wall if wall > 0 else math.inf,
    })
    return result


def make_aircraft(system: VehicleSystem, settings: FlightSettings, i: int) -> JSBSimAircraft:
    """Agent ``i + 1``'s JSBSim aircraft, trimmed at its start (shared by the flight loop and
    ``coopgvf sitl``); the caller closes it."""
    s = settings
    return JSBSimAircraft(s.aircraft[i], s.origin, system.positions[i], float(system.headings[i]),
                          s.initial_speeds[i], rate=s.physics_rate, wind=s.wind,
                          turbulence=s.turbulence, seed=s.seed + i, label=f"agent {i + 1}")

