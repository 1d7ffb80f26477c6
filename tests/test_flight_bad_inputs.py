"""The radio link's bad inputs: one test per row of docs/bad-inputs.md, "The radio link".

Each ``fly`` row runs ``python -m coopgvf.cli fly escort-c172`` in a subprocess, as a user
would, against a hostile endpoint on loopback (:class:`flight_endpoint.FakeFleet`: the four
aircraft in GUIDED, vehicle 4 held in CRUISE, 6 s of vehicle time at 10x) that slips the row's
packets in at t = 3 s. The test checks the exit code, that stderr holds the row's line and no
traceback, the counts in summary.json, and every message ``fly`` sent: finite, within the
clamps, no guidance to the vehicle in CRUISE. The ``sitl`` rows send the row's command from a
hostile ground station to ``coopgvf sitl`` and check the acknowledgement.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from coopgvf.model.geodesy import LocalFrame
from coopgvf.scenario import load_scenario
from flight_endpoint import (
    FakeFleet,
    Injection,
    check_commands,
    free_port,
    ml,
    theta_packet,
    wait_listening,
)

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
PY = [sys.executable, "-m", "coopgvf.cli"]
SCENARIO = load_scenario("escort-c172")
SYSTEM = SCENARIO.build_system()
FRAME = LocalFrame(SCENARIO.origin.latitude, SCENARIO.origin.longitude,
                   SCENARIO.origin.altitude)
MODELS = {i + 1: m for i, m in enumerate(SYSTEM.vehicles)}
DURATION = 6.0
KEY = "a passphrase shared by the formation"


def _tel(kind: str, sysid: int = 1, **fields):
    """A telemetry message of vehicle ``sysid`` at the row's time with ``fields`` replaced."""
    def make(fleet: FakeFleet, t: float):
        msgs = fleet.telemetry(sysid - 1, t, hud=True, hb=False)
        msg = next(m for m in msgs if m.get_type() == kind)
        for k, v in fields.items():
            setattr(msg, k, v)
        return [(sysid, msg)]
    return make


def _theta(agent: int, theta: float = 0.0, thetadot: float = 1.0, t_usec=None, n: int = 1,
           version: float = 1.0, signed: bool = True):
    def make(fleet: FakeFleet, t: float):
        sent = round(t * 1e6) if t_usec is None else t_usec
        start = float(SYSTEM.thetas[agent - 1]) if agent <= SYSTEM.n_agents else 0.0
        theta0 = start + t if theta == 0.0 else theta
        packet = theta_packet(fleet, agent, theta0, thetadot, sent, signed=signed)
        if version != 1.0:  # a foreign layout: the version in data[3]
            from coopgvf.flight.theta import ThetaMessage, encode

            m = encode(ThetaMessage(agent, 1.0, 1.0, t))
            m.data = [1.0, 0.0, 1.0, version] + [0.0] * 54
            packet = fleet.pack(250, m, 191)
        return [packet] * n
    return make


def _reboot(sysid: int):
    def make(fleet: FakeFleet, t: float):
        fleet.offsets[sysid - 1] = t  # its clock starts again from 0
        return []
    return make


@dataclass
class LinkRow:
    id: str
    make: object = None  # what the endpoint slips in at t = 3 s
    args: list = field(default_factory=list)
    code: int = 3
    needle: str = ""  # a line of stderr holds it
    counted: str = ""  # summary.json's fly.gate.refused has this reason
    signed_fleet: bool = False
    fleet: bool = True


ROWS = [
    LinkRow("fly-airspeed-nan", _tel("VFR_HUD", airspeed=math.nan),
            needle="agent 1: refused VFR_HUD.airspeed = nan (VFR_HUD.airspeed not finite; "
                   "1 so far)", counted="refused: VFR_HUD.airspeed not finite"),
    LinkRow("fly-airspeed-inf", _tel("VFR_HUD", airspeed=math.inf),
            needle="agent 1: refused VFR_HUD.airspeed = inf", counted="VFR_HUD.airspeed"),
    LinkRow("fly-yaw-nan", _tel("ATTITUDE", yaw=math.nan),
            needle="agent 1: refused ATTITUDE.yaw = nan (ATTITUDE.yaw not finite; 1 so far)",
            counted="refused: ATTITUDE.yaw not finite"),
    LinkRow("fly-latitude-95", _tel("GLOBAL_POSITION_INT", sysid=2, lat=950_000_000),
            needle="agent 2: refused GLOBAL_POSITION_INT.lat = 95 outside [-90, 90]",
            counted="refused: GLOBAL_POSITION_INT.lat out of range"),
    LinkRow("fly-altitude-minus-2000km",
            _tel("GLOBAL_POSITION_INT", sysid=2, alt=-2_000_000_000),
            needle="agent 2: refused GLOBAL_POSITION_INT.alt = -2e+06 outside [-1000, 30000]",
            counted="refused: GLOBAL_POSITION_INT.alt out of range"),
    LinkRow("fly-clock-jump", _tel("GLOBAL_POSITION_INT", sysid=3, time_boot_ms=4_000_000_000),
            needle="agent 3: refused a position stamped 4000000.000 s", counted="clock jump"),
    LinkRow("fly-reboot", _reboot(2),
            needle="agent 2: rebooted (its clock went back from ",
            counted="refused: clock went back"),
    LinkRow("fly-theta-huge", _theta(3, theta=1e30), args=["--agent", "1", "--agent", "2"],
            needle="peers: refused a theta message of agent 3 with theta 1e+30",
            counted="refused: theta out of range"),
    LinkRow("fly-thetadot-huge", _theta(3, thetadot=3e38), args=["--agent", "1", "--agent", "2"],
            needle="peers: refused a theta message of agent 3 with thetadot 3e+38",
            counted="refused: thetadot out of range"),
    LinkRow("fly-theta-future", _theta(3, t_usec=2**64 - 1),
            args=["--agent", "1", "--agent", "2"],
            needle="peers: refused a theta message of agent 3 sent at 1.84467e+13 s",
            counted="refused: send time out of window"),
    LinkRow("fly-theta-unknown-agent", _theta(9), args=["--agent", "1", "--agent", "2"],
            needle="peers: refused a theta message of agent 9 (the scenario's agents are 1..4)",
            counted="refused: unknown agent"),
    LinkRow("fly-theta-flood", _theta(3, version=2.0, n=10_000),
            args=["--agent", "1", "--agent", "2"],
            needle="peers: refused a theta message: CGVF_THETA message of agent 3 has format "
                   "version 2.0", counted="refused: malformed"),
    LinkRow("fly-unsigned-peer", _theta(3, signed=False), args=["--agent", "1", "--agent", "2",
                                                  "--signing-key", "{key}"],
            needle="link: refused a packet (unsigned; 1 so far)", counted="refused: unsigned",
            signed_fleet=True),
    LinkRow("fly-unsigned-vehicles", None, args=["--signing-key", "{key}", "--wait", "3"],
            code=2, needle="coopgvf: error: no vehicle heard on udpin:127.0.0.1:{port} within "
            "3 s (HEARTBEAT from system id 1, 2, 3, 4, component 1); "),
    LinkRow("fly-duration-1e12", None, args=["--duration", "1e12"], code=2, fleet=False,
            needle="coopgvf: error: --duration: 1e+12 s at control.rate = 50 Hz is "
                   "50000000000001 guidance ticks, whose target states (18 numbers a tick) "
                   "exceed the memory budget of 250000000 numbers; fly at most 100000 s"),
    LinkRow("fly-duration-1e6", None, args=["--duration", "1e6"], code=2, fleet=False,
            needle="coopgvf: error: --duration: 1e+06 s at control.rate = 50 Hz is 50000001 "
                   "guidance ticks, whose target states (18 numbers a tick) exceed the memory "
                   "budget of 250000000 numbers; fly at most 100000 s"),
    LinkRow("fly-duration-2e5", None, args=["--duration", "2e5"], code=2, fleet=False,
            needle="coopgvf: error: --duration: 200000 s recorded every 0.1 s (the output "
                   "interval) is 2e+06 rows, more than 1e+06; fly at most 100000 s or set a "
                   "larger solver.output_interval"),
]


def _run_fly(row: LinkRow, tmp_path: Path):
    port = free_port()
    out = tmp_path / "fly"
    key_file = tmp_path / "key"
    key_file.write_text(KEY + "\n")
    args = [a.replace("{key}", str(key_file)) for a in row.args]
    if "--duration" not in args:
        args += ["--duration", str(DURATION)]
    cmd = [*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}", "--engage",
           "--out", str(out), *args]
    if "--wait" not in args:
        cmd += ["--wait", "5"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    fleet = None
    try:
        if row.fleet:
            import hashlib

            wait_listening(port)
            fleet = FakeFleet(SYSTEM, FRAME, port, DURATION, cruise=(4,),
                              key=hashlib.sha256(KEY.encode()).digest()
                              if row.signed_fleet else None)
            if row.make is not None:
                fleet.injections.append(Injection(3.0, row.make))
            with fleet:
                stdout, stderr = proc.communicate(timeout=90)
        else:
            stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc, stdout, stderr, out, fleet, port


def _timed(row: LinkRow, tmp: Path):
    started = time.monotonic()
    return (*_run_fly(row, tmp), time.monotonic() - started)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every row's flight, three at a time."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(3) as pool:
        futures = {r.id: pool.submit(_timed, r, tmp_path_factory.mktemp(r.id)) for r in ROWS}
        return {k: f.result() for k, f in futures.items()}


@pytest.mark.parametrize("row", ROWS, ids=[r.id for r in ROWS])
def test_link_row(row: LinkRow, outcomes):
    proc, stdout, stderr, out, fleet, port, elapsed = outcomes[row.id]
    assert "Traceback" not in stderr, stderr
    assert proc.returncode == row.code, (stdout, stderr)
    lines = stderr.splitlines()
    needle = row.needle.replace("{port}", str(port))
    assert any(needle in ln for ln in lines), stderr
    if row.code == 2:
        # one line; before it, with a key, the (rate-limited) reports of refused packets
        assert lines[-1].startswith("coopgvf: error: "), stderr
        assert all(ln.startswith("fly: link: refused a packet") for ln in lines[:-1]), stderr
        assert len(lines) <= 2, stderr
        assert not (out / "summary.json").exists()
        if not row.fleet:
            assert elapsed < 20.0  # before any flight (three rows at a time)
        return
    summary = json.loads((out / "summary.json").read_text())
    f = summary["fly"]
    assert f["status"] == "degraded"
    assert "fly: degraded;" in stdout and "messages refused" in stdout
    import xarray as xr  # results.nc says it too: the engine's status, the message why

    with xr.open_dataset(out / "results.nc", engine="netcdf4") as ds:
        assert ds.attrs["status"] == "success", ds.attrs
        assert ds.attrs["message"].startswith("degraded: "), ds.attrs
    reasons = {k for per in f["gate"]["refused"].values() for k in per}
    assert any(row.counted in k for k in reasons), reasons
    guided = {1, 2, 3} if "--agent" not in row.args else {1, 2}
    counts = check_commands(fleet.sent, MODELS, guided)
    assert counts.get("SET_ATTITUDE_TARGET", 0) > 20, counts
    # the reports are rate-limited, the records bounded
    refusals = [ln for ln in lines if "refused" in ln]
    assert len(refusals) <= 2 * len(reasons) + 2, refusals
    assert len(f["events"]) < 50
    if row.id == "fly-theta-flood":
        assert f["gate"]["refused"]["peers"]["refused: malformed"] > 1000
    if row.id == "fly-reboot":
        at = fleet.injections[0].wall  # no guidance after the reboot (0.1 s for the packets
        assert at > 0                  # in flight, 1 s of vehicle time)
        assert all(w < at + 0.1 for w, m in fleet.sent
                   if m.get_type() == "SET_ATTITUDE_TARGET" and m.target_system == 2)
    if row.id == "fly-clock-jump":  # the flight went on to its end on the true clock
        assert f["vehicle_time_final_s"]["3"] == pytest.approx(DURATION)
        assert min(f["commands"][a] for a in "123") > 0.7 * max(f["commands"].values())


def test_every_link_row_is_documented():
    text = (ROOT / "docs" / "bad-inputs.md").read_text(encoding="utf-8")
    section = text.split("### The radio link")[1].split("\n## ")[0]
    documented = set(re.findall(r"\| `([\w.-]+)` \|\n", section))
    assert documented == {r.id for r in ROWS} | {r for r in SITL_ROWS}


# ----------------------------------------------------------------------------- sitl

#: sitl rows: the command sent (``COMMAND_LONG`` fields) and the result expected.
SITL_ROWS = {
    "sitl-set-mode-nan": (ml.MAV_CMD_DO_SET_MODE, [1, math.nan, 0], ml.MAV_RESULT_DENIED),
    "sitl-arm-nan": (ml.MAV_CMD_COMPONENT_ARM_DISARM, [math.nan, 0, 0], ml.MAV_RESULT_DENIED),
    "sitl-speed-nan": (ml.MAV_CMD_DO_CHANGE_SPEED, [0, math.nan, -1], ml.MAV_RESULT_DENIED),
    "sitl-speed-inf": (ml.MAV_CMD_DO_CHANGE_SPEED, [0, math.inf, -1], ml.MAV_RESULT_DENIED),
    "sitl-speed-1e9": (ml.MAV_CMD_DO_CHANGE_SPEED, [0, 1e9, -1], ml.MAV_RESULT_DENIED),
    "sitl-guided-valid": (ml.MAV_CMD_DO_SET_MODE, [1, 15, 0], ml.MAV_RESULT_ACCEPTED),
    "sitl-unsigned-command": (ml.MAV_CMD_DO_SET_MODE, [1, 15, 0], None),
}


def _ground_station(port: int, commands, key: bytes | None = None, sign=()):
    """Send each ``(command, params)`` to vehicle 1 of a sitl talking to ``port``; the
    acknowledgements received, by command index (None: none)."""
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(0.2)
    mav = ml.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = ml.MAVLink(None)
    parser.robust_parsing = True
    acks: dict[int, int | None] = {}
    peer = None
    deadline = time.monotonic() + 60
    while peer is None and time.monotonic() < deadline:
        try:
            _, peer = sock.recvfrom(65536)
        except TimeoutError:
            pass
    assert peer is not None, "sitl never spoke"
    for k, (command, params) in enumerate(commands):
        signed = key is not None and k in sign
        mav.signing.secret_key = key if signed else None
        mav.signing.sign_outgoing = signed
        mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        msg = ml.MAVLink_command_long_message(1, 1, command, 0, *params, 0, 0, 0, 0)
        sock.sendto(bytes(msg.pack(mav)), peer)
        acks[k] = None
        end = time.monotonic() + 1.5
        while time.monotonic() < end and acks[k] is None:
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "COMMAND_ACK" and m.command == command:
                    acks[k] = m.result
    sock.close()
    return acks


@pytest.fixture(scope="module")
def sitl_answers(tmp_path_factory):
    """One sitl with a signing key: every sitl row's command, signed but the unsigned row's;
    the acknowledgements and sitl's output."""
    import hashlib

    tmp = tmp_path_factory.mktemp("sitl")
    (tmp / "key").write_text(KEY + "\n")
    port = free_port()
    proc = subprocess.Popen([*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{port}",
                             "--speedup", "1", "--duration", "12", "--signing-key",
                             str(tmp / "key")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL)
    names = list(SITL_ROWS)
    try:
        acks = _ground_station(port, [SITL_ROWS[n][:2] for n in names],
                               hashlib.sha256(KEY.encode()).digest(),
                               sign={k for k, n in enumerate(names) if "unsigned" not in n})
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return {n: acks[k] for k, n in enumerate(names)}, out + err, proc.returncode


@pytest.mark.parametrize("name", list(SITL_ROWS))
def test_sitl_row(name, sitl_answers):
    answers, output, _code = sitl_answers
    assert "Traceback" not in output, output
    assert answers[name] == SITL_ROWS[name][2], (answers, output)
    assert _code == 0, output
    if name == "sitl-unsigned-command":
        assert "'refused: unsigned': 1" in output, output
    elif "valid" not in name:
        assert "sitl: refused" in output and "vehicle 1" in output, output
