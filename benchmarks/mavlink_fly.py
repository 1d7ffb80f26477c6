"""The table of docs/mavlink.md: ``coopgvf fly`` over MAVLink against the JSBSim simulation.

Run on demand (not part of the test suite; about 2 minutes, loopback UDP only)::

    .venv/bin/python benchmarks/mavlink_fly.py [--duration 200] [--speedup 10]

It runs ``coopgvf run escort-c172 --set t_end=DURATION`` (the JSBSim simulation), then the
command pair ``coopgvf fly ... --engage`` against ``coopgvf sitl ... --speedup K`` on a free
127.0.0.1 port, without and with 20 % seeded packet loss both ways, measures each run with
:func:`coopgvf.engine.flight_measures.flight_metrics` over the last 60 s and prints the table, the
tick-to-send latency (median, 99th percentile) of each MAVLink run and a JSON line.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = [sys.executable, "-m", "coopgvf.cli"]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pair(out: Path, duration: float, speedup: float, sitl_args=()) -> dict:
    port = _free_port()
    fly = subprocess.Popen([*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}",
                            "--engage", "--duration", str(duration), "--out", str(out)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4.0)
        subprocess.run([*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{port}",
                        "--speedup", str(speedup), "--duration", str(duration + 2),
                        *sitl_args], check=True, capture_output=True,
                       timeout=duration / speedup * 5 + 60)
        _, err = fly.communicate(timeout=300)
    finally:
        if fly.poll() is None:
            fly.kill()
            fly.wait()
    if fly.returncode != 0:
        raise SystemExit(f"fly failed: {err}")
    return json.loads((out / "summary.json").read_text())["fly"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--speedup", type=float, default=10.0)
    args = ap.parse_args()
    from coopgvf.engine.flight_measures import flight_metrics
    from coopgvf.scenario.runner import load_run

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        sim = Path(tmp) / "sim"
        subprocess.run([*PY, "run", "escort-c172", "--set", f"t_end={args.duration:g}", "--out",
                        str(sim), "--no-figures", "--quiet"], check=True)
        rows["JSBSim simulation"] = (flight_metrics(load_run(sim), window=60.0), None)
        for label, extra in (("fly over MAVLink", ()),
                             ("fly, 20 % loss both ways", ("--loss", "0.2", "--seed", "7"))):
            out = Path(tmp) / label.replace(" ", "_").replace(",", "").replace("%", "pc")
            summary = _pair(out, args.duration, args.speedup, extra)
            rows[label] = (flight_metrics(load_run(out), window=60.0),
                           summary["tick_to_send_ms"])
    print(f"escort-c172, {args.duration:g} s, sitl --speedup {args.speedup:g}, last 60 s")
    print("| run | path error (m) | % of size | coordination | % of a lap | < 2 % after (s) |"
          " tick to send median / p99 (ms) |")
    for label, (m, lat) in rows.items():
        latency = "-" if lat is None else f"{lat['median']:.3f} / {lat['p99']:.3f}"
        print(f"| {label} | {m['path_error_max_m']:.1f} | {m['path_error_max_pct']:.2f} | "
              f"{m['coordination_max']:.3f} | {m['coordination_max_pct_lap']:.3f} | "
              f"{m['reach_s']} | {latency} |")
    print(json.dumps({k: {"metrics": m, "tick_to_send_ms": lat}
                      for k, (m, lat) in rows.items()}))


if __name__ == "__main__":
    main()
