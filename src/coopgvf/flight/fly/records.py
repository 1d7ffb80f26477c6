"""The records of a ``coopgvf fly`` flight: the summary, the result built from the rows each
vehicle recorded (:func:`~coopgvf.engine.jsbsim_flight.flight_result` for aircraft, the
kinematic series for multirotors and rovers), and DIR/results.nc, DIR/summary.json and
DIR/flight.mcap written in one commit."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from coopgvf.engine.jsbsim_flight import SERIES, FlightSettings, flight_result

if TYPE_CHECKING:
    from coopgvf.flight.fly.options import FlyOptions


def write(scenario, system, vehicles, mine, frame, control, rate, target, times, every_out,
          events, latencies, status, wall, o: FlyOptions, comm, thetas,
          fixed: bool, tally, bounds) -> dict[str, Any]:
    """The flight's summary, and with ``o.out`` its records written in DIR."""
    rows = sorted(set.intersection(*(set(v.rows) for v in vehicles.values())))
    lat = np.asarray(latencies) * 1e3
    summary: dict[str, Any] = {
        "scenario": scenario.name, "urls": list(o.urls), "agents": list(mine), "status": status,
        "wall_s": wall, "events": list(events),
        "events_not_listed": getattr(events, "not_listed", 0),
        "gate": {**tally.as_dict(), "signed": o.signing_key is not None,
                 "theta_bounds": {"rate": bounds.rate, "spread": bounds.spread,
                                  "window_s": bounds.window}},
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
                       "failed" if status == "lost" else
                       "success" if status == "degraded" else status, wall)
        if status == "degraded":  # results.nc's status is one of the engine's three; its
            # message says what summary.json's ``fly`` section counts
            result.message = ("degraded: flown to the end, but inputs were refused or commands "
                              "withheld (summary.json's fly section counts them)")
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
                                     result, p, source="coopgvf fly", managed=False)})
            summary = full
        else:  # nothing to record (fewer than two ticks): the summary alone, as the run
            from coopgvf.outputs.run_data import write_run_files

            summary = {"fly": summary}
            text = json.dumps(summary, indent=2, default=float) + "\n"
            write_run_files(out, {"summary.json": lambda p: p.write_text(text)})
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
        rec["roll"].append([-p[6] for p in per])  # {I}'s sign, as the JSBSim loop records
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
                       "counter-clockwise (ENU, REP 103), unwrapped; NaN for a multirotor"),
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
