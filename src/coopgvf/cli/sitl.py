"""``coopgvf sitl``: the arguments of the test vehicles, serving them, and the closing lines."""

from __future__ import annotations

import sys

from coopgvf.errors import CoopGVFError
from coopgvf.flight.sitl import serve


def _parse_mute(items) -> dict[int, float]:
    out = {}
    for item in items or ():
        try:
            agent, t = item.split(":")
            out[int(agent)] = float(t)
        except ValueError:
            raise CoopGVFError(f"--mute: expected AGENT:SECONDS, got {item!r}") from None
    return out


def run(args) -> int:
    """``coopgvf sitl``: serve until ``--duration`` of vehicle time is flown."""
    from coopgvf.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    summary = serve(scenario, args.mavlink, speedup=args.speedup, duration=args.duration,
                    rate=args.rate, guided_timeout=args.guided_timeout, loss=args.loss,
                    seed=args.seed, mute=_parse_mute(args.mute), armed=not args.disarmed,
                    agents=set(args.agent) if args.agent else None,
                    autopilot=getattr(args, "autopilot", "ardupilot"))
    print(f"sitl: received {summary['received']}", file=sys.stderr)
    for e in summary["events"]:
        print(e, file=sys.stderr)
    print(f"sitl: {len(summary['vehicles'])} vehicles flew {summary['flown_s']:.1f} s in "
          f"{summary['wall_s']:.1f} s wall; {summary['packets_sent']} packets, "
          f"{summary['packets_dropped']} dropped by --loss")
    return 0
