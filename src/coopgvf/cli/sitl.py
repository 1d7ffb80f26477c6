"""``coopgvf sitl``: the arguments of the test vehicles, serving them, and the closing lines."""

from __future__ import annotations

import argparse
import sys

from coopgvf.cli.fly import foxglove_address
from coopgvf.errors import CoopGVFError

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``coopgvf sitl`` and its arguments."""
    si = subparsers.add_parser("sitl", help="serve a scenario's JSBSim and kinematic agents as "
                               "MAVLink test vehicles")
    si.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    si.add_argument("--mavlink", metavar="URL", action="append", required=True,
                    help="pymavlink connection (repeatable: every link hears every vehicle)")
    si.add_argument("--speedup", type=float, default=1.0, metavar="K",
                    help="vehicle time per wall second (0: as fast as possible)")
    si.add_argument("--duration", type=float, metavar="S", help="vehicle seconds (default t_end)")
    si.add_argument("--rate", type=float, default=4.0, metavar="HZ",
                    help="default telemetry rate in vehicle time, before any "
                    "MAV_CMD_SET_MESSAGE_INTERVAL (4 Hz, MAVProxy's stream rate)")
    si.add_argument("--guided-timeout", type=float, metavar="S",
                    help="no guidance for this long: loiter in GUIDED (aircraft), stop "
                    "(ArduPilot) or leave OFFBOARD (PX4); default 3 s, PX4 1 s")
    si.add_argument("--param", action="append", metavar="AGENT:NAME=VALUE",
                    help="set a vehicle's parameter at start (repeatable), e.g. "
                    "2:AIRSPEED_MIN=20; docs/mavlink.md lists those modelled")
    si.add_argument("--ideal", action="store_true",
                    help="idealised aircraft: pitch read as the flight-path angle, own "
                    "airspeed loop, CRUISE after the guided timeout (not ArduPlane's rules)")
    si.add_argument("--autopilot", choices=("ardupilot", "px4"), default="ardupilot",
                    help="the modes the kinematic vehicles report (default ardupilot)")
    si.add_argument("--loss", type=float, default=0.0, metavar="P",
                    help="test feature: drop each packet, both ways, with probability P")
    si.add_argument("--seed", type=int, default=0, help="seed of --loss")
    si.add_argument("--mute", action="append", metavar="AGENT:T",
                    help="test feature: vehicle AGENT stops sending at vehicle time T")
    si.add_argument("--disarmed", action="store_true", help="start the vehicles disarmed")
    si.add_argument("--agent", type=int, action="append", metavar="N",
                    help="serve only agent N (repeatable; default every agent it can serve)")
    si.add_argument("--foxglove", metavar="[HOST:]PORT", type=foxglove_address,
                    help="stream the flight live to Foxglove over its WebSocket protocol on this "
                         "address (host 127.0.0.1 unless given; needs coopgvf[live])")
    si.add_argument("--signing-key", metavar="FILE",
                    help="MAVLink 2 signing: sign all sent, refuse unsigned or wrongly signed "
                    "(FILE: 64 hex digits or a passphrase)")
    si.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value")


def _parse_mute(items) -> dict[int, float]:
    out = {}
    for item in items or ():
        try:
            agent, t = item.split(":")
            out[int(agent)] = float(t)
        except ValueError:
            raise CoopGVFError(f"--mute: expected AGENT:SECONDS, got {item!r}") from None
    return out


def run(args: argparse.Namespace) -> int:
    """``coopgvf sitl``: serve until ``--duration`` of vehicle time is flown."""
    from coopgvf.flight.sitl import serve
    from coopgvf.flight.sitl.params import parse_param_option
    from coopgvf.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    summary = serve(scenario, args.mavlink, speedup=args.speedup, duration=args.duration,
                    rate=args.rate, guided_timeout=args.guided_timeout, loss=args.loss,
                    seed=args.seed, mute=_parse_mute(args.mute), armed=not args.disarmed,
                    agents=set(args.agent) if args.agent else None,
                    autopilot=getattr(args, "autopilot", "ardupilot"),
                    signing_key=args.signing_key,
                    params=[parse_param_option(p) for p in args.param or ()],
                    ideal=args.ideal, foxglove=getattr(args, "foxglove", None))
    print(f"sitl: received {summary['received']}", file=sys.stderr)
    if summary.get("statustexts"):
        print(f"sitl: {summary['statustexts']} STATUSTEXT sent (ArduPlane's \"Set airspeed\")",
              file=sys.stderr)
    if summary["refused"]:
        print(f"sitl: refused {summary['refused']}", file=sys.stderr)
    for e in summary["events"]:
        print(e, file=sys.stderr)
    print(f"sitl: {len(summary['vehicles'])} vehicles flew {summary['flown_s']:.1f} s in "
          f"{summary['wall_s']:.1f} s wall; {summary['packets_sent']} packets, "
          f"{summary['packets_dropped']} dropped by --loss")
    return 0
