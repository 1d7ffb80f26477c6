"""``coopgvf fly``: the arguments of a MAVLink flight, the flight, and its closing lines."""

from __future__ import annotations

from pathlib import Path

from coopgvf.flight.fly import FlyOptions, fly


def _agents(items) -> tuple[int, ...] | None:
    return None if not items else tuple(sorted(set(int(a) for a in items)))


def run(args) -> int:
    """``coopgvf fly``: guide the vehicles, write DIR/results.nc, summary.json, flight.mcap."""
    from coopgvf.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out = Path(args.out) if args.out else Path("out") / f"{scenario.name}-fly"
    summary = fly(scenario, FlyOptions(
        tuple(args.mavlink), engage=args.engage, agents=_agents(args.agent),
        duration=args.duration, telemetry_timeout=args.telemetry_timeout, wait=args.wait,
        out=out, force=args.force))
    f = summary["fly"]
    m = summary.get("fly", {}).get("metrics")
    line = f"fly: {f['status']}; commands {f['commands']}"
    if m is not None:
        line += (f"; last {f['metrics_last_s']:g} s: path error {m['path_error_max_pct']:.2f} % "
                 f"of the path's size, coordination {m['coordination_max_pct_lap']:.2f} % of a "
                 "lap")
    print(line)
    print(f"results written to {out}")
    return 130 if f["status"] == "interrupted" else 0 if f["status"] == "success" else 1
