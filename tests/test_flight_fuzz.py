"""Fuzzing ``coopgvf fly`` and ``coopgvf sitl`` over loopback UDP with hostile endpoints.

``fly``: each example is one short flight of escort-c172 (in this process, 3 s of vehicle time
at 20 times real time) against :class:`flight_endpoint.FakeFleet`, which mixes into the valid
telemetry a random list of hostile packets (hypothesis): fields NaN, infinite, huge, negative
or out of range, clock jumps and rewinds, wrong system and component ids, theta messages of
any agent with any values and send times, floods, garbage bytes. Every message ``fly`` sends
is checked (finite, within the clamps, no guidance to the vehicle held in CRUISE); the flight
must end without an exception, and its summary.json must be strict JSON of bounded size.

``sitl``: each example serves a test vehicle (an aircraft of escort-c172 or a multirotor) for
a few seconds of vehicle time while a hostile ground station sends random commands (any
parameter, NaN, infinite, huge), attitude targets, setpoints, floods and garbage: ``sitl``
must never raise, never accept an out-of-range command, and its telemetry must stay finite.

The seeds are fixed (``derandomize``) so that CI is reproducible; the sizes (flights, packets
sent, commands checked) are printed with ``-s`` and recorded in docs/mavlink.md.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coopgvf.flight.fly import FlyOptions, fly
from coopgvf.model.geodesy import LocalFrame
from coopgvf.scenario import load_scenario, load_text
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

SCENARIO = load_scenario("escort-c172")
SYSTEM = SCENARIO.build_system()
FRAME = LocalFrame(SCENARIO.origin.latitude, SCENARIO.origin.longitude,
                   SCENARIO.origin.altitude)
MODELS = {i + 1: m for i, m in enumerate(SYSTEM.vehicles)}
DURATION = 3.0
SIZES = {"fly flights": 0, "fly packets sent": 0, "fly hostile packets": 0,
         "fly messages checked": 0, "sitl runs": 0, "sitl packets sent": 0,
         "sitl acks checked": 0, "fly commands checked": 0, "fly commands withheld": 0,
         "fly messages refused": 0}

FLOATS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e30, -1e30, 3e38, 0.0, -1.0, 1e9]),
    st.floats(allow_nan=True, allow_infinity=True, width=32),
)
INTS = {"lat": st.integers(-2**31, 2**31 - 1), "lon": st.integers(-2**31, 2**31 - 1),
        "alt": st.integers(-2**31, 2**31 - 1), "time_boot_ms": st.integers(0, 2**32 - 1),
        "hdg": st.integers(0, 2**16 - 1)}
FIELDS = {"VFR_HUD": ["airspeed", "groundspeed", "alt", "climb"],
          "ATTITUDE": ["roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"],
          "GLOBAL_POSITION_INT": list(INTS)}


@st.composite
def hostile(draw):
    """One hostile act: a function ``make(fleet, t)`` giving its packets."""
    what = draw(st.sampled_from(["field", "field", "clock", "sysid", "theta", "theta",
                                 "flood", "garbage"]))
    sysid = draw(st.integers(1, 4))
    if what == "field":
        kind = draw(st.sampled_from(sorted(FIELDS)))
        name = draw(st.sampled_from(FIELDS[kind]))
        value = draw(INTS[name] if name in INTS else FLOATS)
        return _telemetry(sysid, kind, {name: value})
    if what == "clock":
        shift = draw(st.sampled_from([-1e6, -100.0, -2.0, -0.5, 0.0, 20.0, 1e4, 4e6]))
        return _shifted(sysid, shift, draw(st.integers(1, 8)))
    if what == "sysid":  # valid telemetry under a wrong system or component id
        wrong = draw(st.sampled_from([0, 5, 200, 255]))
        comp = draw(st.sampled_from([1, 0, 190]))

        def make(fleet, t):
            return [(wrong, m, comp) for m in fleet.telemetry(sysid - 1, t, True, True)]
        return make
    if what == "theta":
        agent = draw(st.sampled_from([0, 1, 2, 3, 4, 5, 9, 65535]))
        theta, rate = draw(FLOATS | st.floats(-100, 100)), draw(FLOATS | st.floats(-5, 5))
        when = draw(st.sampled_from([None, 0, 2**64 - 1, 10**6]) | st.integers(0, 2**64 - 1))
        n = draw(st.sampled_from([1, 1, 3, 500]))

        def make(fleet, t):
            sent = round(t * 1e6) if when is None else when
            return [theta_packet(fleet, agent, theta, rate, sent)] * n
        return make
    if what == "flood":
        n = draw(st.integers(100, 3000))
        return _telemetry(sysid, "ATTITUDE", {"yaw": math.nan}, n)
    data, n = draw(st.binary(min_size=1, max_size=300)), draw(st.integers(1, 50))
    return lambda fleet, t: [data] * n


def _telemetry(sysid: int, kind: str, fields: dict, n: int = 1):
    def make(fleet, t):
        msg = next(m for m in fleet.telemetry(sysid - 1, t, True, False)
                   if m.get_type() == kind)
        for k, v in fields.items():
            setattr(msg, k, v)
        return [(sysid, msg)] * n
    return make


def _shifted(sysid: int, shift: float, count: int):
    """``count`` positions of vehicle ``sysid`` stamped ``shift`` s away from its clock."""
    def make(fleet, t):
        out = []
        for k in range(count):
            msg = next(m for m in fleet.telemetry(sysid - 1, t + 0.02 * k, False, False)
                       if m.get_type() == "GLOBAL_POSITION_INT")
            msg.time_boot_ms = min(max(round((t + shift + 0.02 * k) * 1000), 0), 2**32 - 1)
            out.append((sysid, msg))
        return out
    return make


def _check_summary(path: Path) -> dict:
    text = path.read_text()
    assert len(text) < 400_000, len(text)

    def refuse(name):
        raise AssertionError(f"summary.json holds {name}")

    summary = json.loads(text, parse_constant=refuse)
    f = summary["fly"]
    assert len(f["events"]) <= 500
    sources = set(f["gate"]["refused"]) | set(f["gate"]["ignored"])
    assert sources <= {"agent 1", "agent 2", "agent 3", "agent 4", "peers", "link"}, sources
    assert f["status"] in ("success", "degraded", "lost"), f["status"]
    return f


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(acts=st.lists(st.tuples(st.floats(0.3, DURATION), hostile()), min_size=1, max_size=6),
       peers=st.booleans())
def test_fuzz_fly_sends_only_finite_commands_within_the_clamps(acts, peers, tmp_path_factory):
    port = free_port()
    fleet = FakeFleet(SYSTEM, FRAME, port, DURATION, speedup=20.0, cruise=(4,))
    fleet.injections = [Injection(t, make) for t, make in acts]

    def start():
        wait_listening(port)
        fleet.thread.start()

    threading.Thread(target=start, daemon=True).start()
    out = tmp_path_factory.mktemp("fuzz") / "fly"
    try:
        summary = fly(SCENARIO, FlyOptions((f"udpin:127.0.0.1:{port}",), engage=True,
                                           agents=(1, 2) if peers else None,
                                           duration=DURATION, wait=3.0, out=out))
    finally:
        fleet.stop.set()
        if fleet.thread.is_alive():
            fleet.thread.join(timeout=10)
        fleet.sock.close()
    f = _check_summary(out / "summary.json")
    assert f["status"] == summary["fly"]["status"]
    counts = check_commands(fleet.sent, MODELS, {1, 2} if peers else {1, 2, 3})
    SIZES["fly flights"] += 1
    SIZES["fly packets sent"] += fleet.packets
    SIZES["fly hostile packets"] += sum(len(i.make(fleet, 1.0)) for i in fleet.injections)
    SIZES["fly messages checked"] += sum(counts.values())
    SIZES["fly commands checked"] += counts.get("SET_ATTITUDE_TARGET", 0) + counts.get(
        "COMMAND_LONG", 0)
    refused = [n for per in f["gate"]["refused"].values() for k, n in per.items()]
    withheld = sum(n for per in f["gate"]["refused"].values() for k, n in per.items()
                   if k.startswith("withheld"))
    SIZES["fly commands withheld"] += withheld
    SIZES["fly messages refused"] += sum(refused) - withheld


# ----------------------------------------------------------------------------- sitl

QUAD = """name = "quad"
dimension = 3
t_end = 10.0
[path]
kind = "lissajous"
amplitude = [20.0, 10.0, 10.0]
frequency = [0.1, 0.1, 0.05]
phase = [0.0, "-pi/2", 0.0]
[target]
kind = "aircraft"
position = [0.0, 0.0, 10.0]
attitude = [0.0, 0.0, "pi/4"]
body_velocity = [1.0, 0.0, 0.0]
body_rates = [0.0, 0.0, 0.0]
[field]
k = [0.1, 0.1, 0.1]
[[agents]]
position = [10.0, 0.0, 0.0]
model = "integrator"
v_max = 5.0
"""

COMMANDS = st.sampled_from([ml.MAV_CMD_DO_SET_MODE, ml.MAV_CMD_COMPONENT_ARM_DISARM,
                            ml.MAV_CMD_DO_CHANGE_SPEED, ml.MAV_CMD_SET_MESSAGE_INTERVAL, 400,
                            176, 178, 0, 65535])
PARAMS = st.one_of(FLOATS, st.sampled_from([0.0, 1.0, 15.0, 4.0, 40.0, 50.0, -1.0, 1.5, 33.0,
                                            2e4]))


@st.composite
def ground_station_acts(draw):
    what = draw(st.sampled_from(["command", "command", "command", "attitude", "setpoint",
                                 "flood", "garbage"]))
    if what == "command":
        return ("command", draw(COMMANDS), draw(st.lists(PARAMS, min_size=7, max_size=7)))
    if what == "attitude":
        return ("attitude", draw(st.lists(FLOATS | st.floats(-1, 1), min_size=4,
                                          max_size=4)))
    if what == "setpoint":
        return ("setpoint", draw(st.lists(FLOATS | st.floats(-10, 10), min_size=4,
                                          max_size=4)))
    if what == "flood":
        return ("flood", draw(st.integers(100, 2000)))
    return ("garbage", draw(st.binary(min_size=1, max_size=200)))


def _station(port: int, acts, record: dict, stop: threading.Event) -> None:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(0.05)
    mav = ml.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = ml.MAVLink(None)
    parser.robust_parsing = True
    peer, pending = None, list(acts)
    sent = record.setdefault("sent", {})  # command -> the params of each, in order
    while not stop.is_set():
        try:
            data, peer = sock.recvfrom(65536)
        except (TimeoutError, OSError):
            data = b""
        for m in parser.parse_buffer(data) or []:
            record.setdefault("messages", []).append(m)
        if peer is not None and pending:
            act = pending.pop(0)
            packets = []
            if act[0] == "command":
                msg = ml.MAVLink_command_long_message(1, 1, act[1], 0, *act[2])
                sent.setdefault(act[1], []).append(tuple(act[2]))
                packets = [msg.pack(mav)]
            elif act[0] == "attitude":
                packets = [ml.MAVLink_set_attitude_target_message(
                    0, 1, 1, 71, act[1], 0, 0, 0, 0.5).pack(mav)]
            elif act[0] == "setpoint":
                vx, vy, vz, yr = act[1]
                packets = [ml.MAVLink_set_position_target_local_ned_message(
                    0, 1, 1, 1, 0b010111000111, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, yr).pack(mav)]
            elif act[0] == "flood":
                flood = (0, math.nan, -1, 0, 0, 0, 0)
                packets = [ml.MAVLink_command_long_message(
                    1, 1, ml.MAV_CMD_DO_CHANGE_SPEED, 0, *flood).pack(mav)] * act[1]
                sent.setdefault(ml.MAV_CMD_DO_CHANGE_SPEED, []).extend([flood] * act[1])
            else:
                packets = [act[1]]
            for p in packets:
                try:
                    sock.sendto(bytes(p), peer)
                except OSError:
                    pass
            record["packets"] = record.get("packets", 0) + len(packets)
            record.setdefault("commands", []).append(act)
    sock.close()


def _valid(command: int, params, aircraft: bool, v_min, v_max) -> bool:
    """Whether a command may be accepted (its parameters in range)."""
    def integer(p):
        return math.isfinite(p) and p == int(p)

    if command == ml.MAV_CMD_DO_CHANGE_SPEED:  # well formed: accepted (ArduPlane applies it
        # only within [AIRSPEED_MIN, AIRSPEED_MAX], and ignores it outside)
        return (aircraft and params[0] in (0.0, 1.0) and math.isfinite(params[1])
                and 0.0 <= params[1] <= 350.0)
    if command == ml.MAV_CMD_SET_MESSAGE_INTERVAL:
        return params[0] in (30.0, 33.0, 74.0) and math.isfinite(params[1]) and (
            params[1] >= 0 or params[1] == -1)
    if command == ml.MAV_CMD_COMPONENT_ARM_DISARM:
        return params[0] in (0.0, 1.0)
    if command == ml.MAV_CMD_DO_SET_MODE:
        return all(integer(p) for p in params[:3])
    return False


def _finite_telemetry(m) -> bool:
    kind = m.get_type()
    if kind == "ATTITUDE":
        return all(math.isfinite(getattr(m, k)) for k in ("roll", "pitch", "yaw"))
    if kind == "VFR_HUD":
        return all(math.isfinite(getattr(m, k)) for k in ("airspeed", "groundspeed", "alt"))
    return True


@settings(max_examples=16, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(acts=st.lists(ground_station_acts(), min_size=3, max_size=20),
       aircraft=st.booleans())
def test_fuzz_sitl_never_crashes_nor_accepts_a_bad_command(acts, aircraft):
    from coopgvf.flight.sitl import serve

    scenario = SCENARIO if aircraft else load_text(QUAD)
    port = free_port()
    record: dict = {}
    stop = threading.Event()
    station = threading.Thread(target=_station, args=(port, acts, record, stop), daemon=True)
    station.start()
    try:
        summary = serve(scenario, f"udpout:127.0.0.1:{port}", speedup=4.0, duration=3.0,
                        agents={1})
    finally:
        stop.set()
        station.join(timeout=10)
    assert summary["flown_s"] == pytest.approx(3.0, abs=0.05)
    messages = record.get("messages", [])
    assert messages, "sitl sent nothing"
    assert all(_finite_telemetry(m) for m in messages)
    v_min, v_max = (MODELS[1].v_min, MODELS[1].v_max) if aircraft else (None, None)
    acks: dict[int, list[int]] = {}
    for m in messages:
        if m.get_type() == "COMMAND_ACK":
            acks.setdefault(m.command, []).append(m.result)
    for command, sent in record.get("sent", {}).items():
        results = acks.get(command, [])
        # every command is answered, in order, but a flood's answers may be cut off by the
        # end of the run or overflow our socket: then only the accepted ones are counted
        assert len(results) <= len(sent), (command, len(results), len(sent))
        valid = [_valid(command, p, aircraft, v_min, v_max) for p in sent]
        SIZES["sitl acks checked"] += len(results)
        if len(results) == len(sent):
            bad = [p for p, ok, r in zip(sent, valid, results, strict=True)
                   if r == ml.MAV_RESULT_ACCEPTED and not ok]
            assert not bad, (command, bad)
        else:
            assert results.count(ml.MAV_RESULT_ACCEPTED) <= sum(valid), command
    SIZES["sitl runs"] += 1
    SIZES["sitl packets sent"] += record.get("packets", 0)


def test_fuzz_sizes():
    """The fuzzing's size (run after the fuzz tests in this file): printed for the docs."""
    print(f"\nfuzz sizes: {SIZES}")
    if SIZES["fly flights"]:
        assert SIZES["fly messages checked"] > 100 * SIZES["fly flights"]


def test_sitl_keeps_real_time_under_a_flood_and_garbage():
    """8,000 packets/s of commands out of range (each answered DENIED) and 2,000 garbage
    datagrams, for 5 s of vehicle time at real time: sitl keeps its pace and flies on."""
    import os

    from coopgvf.flight.sitl import serve

    port = free_port()
    stop = threading.Event()
    counts = {"flood": 0, "garbage": 0, "acks": 0}

    def station():
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.5)
        mav = ml.MAVLink(None, srcSystem=255, srcComponent=190)
        parser = ml.MAVLink(None)
        parser.robust_parsing = True
        _, peer = sock.recvfrom(65536)
        bad = bytes(ml.MAVLink_command_long_message(
            1, 1, ml.MAV_CMD_DO_CHANGE_SPEED, 0, 0, math.nan, -1, 0, 0, 0, 0).pack(mav))
        sock.setblocking(False)
        start = time.monotonic()
        while not stop.is_set():
            for _ in range(80):  # 80 every 10 ms: 8,000 a second
                sock.sendto(bad, peer)
                counts["flood"] += 1
            if counts["garbage"] < 2000:
                for _ in range(20):
                    sock.sendto(os.urandom(64), peer)
                    counts["garbage"] += 1
            try:
                while True:
                    for m in parser.parse_buffer(sock.recv(65536)) or []:
                        counts["acks"] += m.get_type() == "COMMAND_ACK"
            except (BlockingIOError, OSError):
                pass
            ahead = start + 0.01 * (counts["flood"] // 80) - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
        sock.close()

    thread = threading.Thread(target=station, daemon=True)
    thread.start()
    try:
        summary = serve(SCENARIO, f"udpout:127.0.0.1:{port}", speedup=1.0, duration=5.0,
                        agents={1})
    finally:
        stop.set()
        thread.join(timeout=10)
    assert summary["flown_s"] == pytest.approx(5.0, abs=0.05)
    assert summary["wall_s"] < 5.0 * 1.1, summary["wall_s"]
    assert counts["garbage"] == 2000 and counts["flood"] > 30_000, counts
    assert summary["refused"]["vehicle 1"]["refused: COMMAND_LONG"] > 20_000, summary
    assert counts["acks"] > 20_000, counts
