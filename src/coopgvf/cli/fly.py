"""``coopgvf fly``: the arguments of a MAVLink flight, the flight, and its closing lines."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "foxglove_address", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf fly`` and its arguments."""
    fl = subparsers.add_parser("fly", help="guide MAVLink 2 vehicles (ArduPilot GUIDED, PX4 "
                               "OFFBOARD) by a scenario")
    fl.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    fl.add_argument("--mavlink", metavar="URL", action="append", required=True,
                    help="pymavlink connection: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
                    "or DEVICE,BAUD")
    fl.add_argument("--engage", action="store_true",
                    help="request GUIDED (PX4: OFFBOARD) from armed vehicles")
    fl.add_argument("--agent", type=int, action="append", metavar="N",
                    help="guide only agent N (repeatable; default every agent)")
    fl.add_argument("--duration", type=float, metavar="S", help="vehicle seconds (default t_end)")
    fl.add_argument("--telemetry-timeout", type=float, default=1.0, metavar="S",
                    help="stop commanding a vehicle whose position is older (wall s)")
    fl.add_argument("--wait", type=float, default=10.0, metavar="S",
                    help="give up when no vehicle is heard for this long (wall s)")
    fl.add_argument("--out", metavar="DIR", help="output directory (default out/<name>-fly)")
    fl.add_argument("--force", action="store_true", help="replace results already in DIR")
    fl.add_argument("--foxglove", metavar="[HOST:]PORT", type=foxglove_address,
                    help="stream the flight live to Foxglove over its WebSocket protocol on this "
                         "address (host 127.0.0.1 unless given; needs coopgvf[live])")
    fl.add_argument("--signing-key", metavar="FILE",
                    help="MAVLink 2 signing: sign all sent, refuse unsigned or wrongly signed "
                    "(FILE: 64 hex digits or a passphrase)")
    fl.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value")


def _agents(items) -> tuple[int, ...] | None:
    return None if not items else tuple(sorted(set(int(a) for a in items)))


def foxglove_address(text: str) -> str:
    """``--foxglove``'s value, checked while the command line is read (before anything is
    opened or written): ``[HOST:]PORT``."""
    from coopgvf.errors import CoopGVFError
    from coopgvf.flight.live import parse_address

    try:
        parse_address(text)
    except CoopGVFError as err:  # argparse names the option itself
        raise argparse.ArgumentTypeError(str(err).removeprefix("--foxglove ")) from None
    return text


def run(args: argparse.Namespace) -> int:
    """``coopgvf fly``: guide the vehicles, write DIR/results.nc, summary.json, flight.mcap."""
    from coopgvf.flight.fly import FlyOptions, fly
    from coopgvf.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    out = Path(args.out) if args.out else Path("out") / f"{scenario.name}-fly"
    summary = fly(scenario, FlyOptions(
        tuple(args.mavlink), engage=args.engage, agents=_agents(args.agent),
        duration=args.duration, telemetry_timeout=args.telemetry_timeout, wait=args.wait,
        out=out, force=args.force,
        signing_key=Path(args.signing_key) if args.signing_key else None,
        foxglove=getattr(args, "foxglove", None)))
    f = summary["fly"]
    m = summary.get("fly", {}).get("metrics")
    line = f"fly: {f['status']}; commands {f['commands']}"
    if m is not None:
        line += (f"; last {f['metrics_last_s']:g} s: path error {m['path_error_max_pct']:.2f} % "
                 f"of the path's size, coordination {m['coordination_max_pct_lap']:.2f} % of a "
                 "lap")
    gate = f.get("gate", {})
    if gate.get("total"):
        refused = sum(n for per in gate["refused"].values() for k, n in per.items()
                      if k.startswith("refused"))
        line += (f"; {refused} messages refused, {gate['total'] - refused} commands withheld "
                 "(summary.json: fly.gate)")
    print(line)
    print(f"results written to {out}")
    return EXIT_CODES.get(f["status"], 1)


#: The exit code of each status of a flight: success 0; degraded 3 (flown to the end, but
#: messages were refused or commands withheld); interrupted 130; lost (nothing heard) 1.
EXIT_CODES = {"success": 0, "degraded": 3, "interrupted": 130, "lost": 1}
