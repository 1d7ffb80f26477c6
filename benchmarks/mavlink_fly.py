"""The tables of docs/mavlink.md: ``coopgvf fly`` over MAVLink against the JSBSim simulation.

Run on demand (not part of the test suite; 1-5 minutes, loopback UDP only)::

    .venv/bin/python benchmarks/mavlink_fly.py [--duration 200] [--speedup 10]
        [--runs simulation,nominal,loss,signed] [--before-src DIR]

It runs (``--runs``, all by default) ``coopgvf run escort-c172 --set t_end=DURATION`` (the
JSBSim simulation), then the command pair ``coopgvf fly ... --engage`` against ``coopgvf sitl
... --speedup K`` on a free 127.0.0.1 port: nominal, with 20 % seeded packet loss both ways,
and signed (both with ``--signing-key``, a fresh random key). ``--before-src DIR`` adds a
nominal pair of the code in ``DIR`` (``PYTHONPATH=DIR``, e.g. an earlier commit's ``src``
unpacked by ``git archive``), so that a change is measured side by side under the same load.
Each run is measured with :func:`coopgvf.engine.flight_measures.flight_metrics` over the last
60 s; the table, the tick-to-send latency (median, 99th percentile) of each MAVLink run and a
JSON line are printed.
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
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


def _pair(out: Path, duration: float, speedup: float, sitl_args=(), fly_args=(),
          src: str | None = None) -> dict:
    port = _free_port()
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src
    fly = subprocess.Popen([*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}",
                            "--engage", "--duration", str(duration), "--out", str(out),
                            *fly_args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           text=True, env=env)
    try:
        time.sleep(4.0)
        subprocess.run([*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{port}",
                        "--speedup", str(speedup), "--duration", str(duration + 2),
                        *sitl_args], check=True, capture_output=True,
                       timeout=duration / speedup * 5 + 60, env=env)
        _, err = fly.communicate(timeout=300)
    finally:
        if fly.poll() is None:
            fly.kill()
            fly.wait()
    if fly.returncode != 0:
        raise SystemExit(f"fly failed: {err}")
    return json.loads((out / "summary.json").read_text())["fly"]


RUNS = ("simulation", "nominal", "loss", "signed")


def command_latency(n: int) -> dict:
    """Tick to send of one aircraft's command (the barrier, the quaternion, packing and
    ``sendto`` of ``SET_ATTITUDE_TARGET`` and ``DO_CHANGE_SPEED``), unsigned and signed in
    turns on two UDP links to a local socket, so both see the same load: ms, median and p99."""
    import numpy as np

    from coopgvf.flight.fly.commands import command
    from coopgvf.flight.fly.options import FlyOptions
    from coopgvf.flight.fly.vehicle import Vehicle
    from coopgvf.flight.gate import Tally
    from coopgvf.flight.link import ARDUPLANE, mavutil, open_link
    from coopgvf.flight.signing import sign
    from coopgvf.model.vehicles import FixedWingModel

    ml = mavutil().mavlink
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    url = f"udpout:127.0.0.1:{sink.getsockname()[1]}"
    plain = open_link(url, source_system=255, source_component=190)
    signed = open_link(url, source_system=255, source_component=190)
    sign(signed, secrets.token_bytes(32), lambda *a: None)
    model = FixedWingModel(v_min=30.0, v_max=55.0, bank_max=0.52, climb_rate_max=3.0)
    options = FlyOptions((url,))
    tally = Tally(lambda text: None)
    out = {"unsigned": [], "signed": []}
    vehicles = {}
    for label, conn in (("unsigned", plain), ("signed", signed)):
        v = Vehicle(1, None, None, 1, "fixed-wing", modes=ARDUPLANE, mode="GUIDED",
                    armed=True, conn=conn, yaw_ned=0.3)
        vehicles[label] = v
    rng = np.random.default_rng(1)
    for k in range(n):
        for label in ("unsigned", "signed") if k % 2 else ("signed", "unsigned"):
            v = vehicles[label]
            air, roll, climb = rng.uniform(30, 55), rng.uniform(-0.5, 0.5), rng.uniform(-3, 3)
            t = 0.02 * k
            wall = time.monotonic()
            command(ml, v, t, (air, roll, climb), None, options, [], None, out[label], wall,
                    model, tally)
        while True:  # keep the sink empty
            sink.setblocking(False)
            try:
                sink.recv(65536)
            except BlockingIOError:
                break
    assert tally.total == 0
    return {k: {"median": float(np.median(v) * 1e3), "p99": float(np.percentile(v, 99) * 1e3),
                "n": len(v)} for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--runs", default=",".join(RUNS), help="comma-separated, of " +
                    ", ".join(RUNS))
    ap.add_argument("--before-src", metavar="DIR", help="also a nominal pair of this src")
    ap.add_argument("--latency", type=int, metavar="N", help="only the tick-to-send latency "
                    "of N commands, unsigned and signed in turns, in this process")
    args = ap.parse_args()
    if args.latency:
        result = command_latency(args.latency)
        print("| commands | median (ms) | p99 (ms) | n |")
        for label, r in result.items():
            print(f"| {label} | {r['median']:.4f} | {r['p99']:.4f} | {r['n']} |")
        print(json.dumps(result))
        return
    runs = args.runs.split(",")
    from coopgvf.engine.flight_measures import flight_metrics
    from coopgvf.scenario.runner import load_run

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        if "simulation" in runs:
            sim = Path(tmp) / "sim"
            subprocess.run([*PY, "run", "escort-c172", "--set", f"t_end={args.duration:g}",
                            "--out", str(sim), "--no-figures", "--quiet"], check=True)
            rows["JSBSim simulation"] = (flight_metrics(load_run(sim), window=60.0), None)
        key = Path(tmp) / "signing.key"
        key.write_text(secrets.token_hex(32) + "\n")
        signed = ("--signing-key", str(key))
        pairs = [("before: fly over MAVLink", (), (), args.before_src)] if args.before_src \
            else []
        pairs += [(label, s_args, f_args, None) for run, label, s_args, f_args in (
            ("nominal", "fly over MAVLink", (), ()),
            ("loss", "fly, 20 % loss both ways", ("--loss", "0.2", "--seed", "7"), ()),
            ("signed", "fly, signed", signed, signed)) if run in runs]
        for label, s_args, f_args, src in pairs:
            out = Path(tmp) / label.replace(" ", "_").replace(",", "").replace("%", "pc") \
                .replace(":", "")
            summary = _pair(out, args.duration, args.speedup, s_args, f_args, src)
            rows[label] = (flight_metrics(load_run(out), window=60.0),
                           summary["tick_to_send_ms"], summary.get("status"))
    print(f"escort-c172, {args.duration:g} s, sitl --speedup {args.speedup:g}, last 60 s")
    print("| run | path error (m) | % of size | coordination | % of a lap | < 2 % after (s) |"
          " tick to send median / p99 (ms) | ticks | status |")
    for label, (m, lat, *status) in rows.items():
        latency = "-" if lat is None else f"{lat['median']:.3f} / {lat['p99']:.3f}"
        print(f"| {label} | {m['path_error_max_m']:.1f} | {m['path_error_max_pct']:.2f} | "
              f"{m['coordination_max']:.3f} | {m['coordination_max_pct_lap']:.3f} | "
              f"{m['reach_s']} | {latency} | {lat['n'] if lat else '-'} | "
              f"{status[0] if status else '-'} |")
    print(json.dumps({k: {"metrics": m, "tick_to_send_ms": lat}
                      for k, (m, lat, *_) in rows.items()}))


if __name__ == "__main__":
    main()
