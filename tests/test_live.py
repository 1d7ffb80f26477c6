"""``--foxglove``: a flight streamed live over the Foxglove WebSocket protocol, read back by an
independent client (``websockets``) that subscribes and decodes every message."""

from __future__ import annotations

import asyncio
import json
import math
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from coopgvf.errors import CoopGVFError
from coopgvf.flight.live import LiveStream, parse_address
from coopgvf.scenario import load_scenario

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

PY = [sys.executable, "-m", "coopgvf.cli"]
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Client:
    """A Foxglove WebSocket client in a thread: connects (retrying until ``patience`` s), then
    subscribes to every channel advertised and keeps ``(topic, log_time, message)`` until the
    server closes the connection or :meth:`stop`."""

    def __init__(self, port: int, patience: float = 30.0) -> None:
        self.port, self.patience = port, patience
        self.channels: dict[int, dict] = {}
        self.messages: list[tuple[str, int, dict]] = []
        self.server_info: dict | None = None
        self.connected = threading.Event()
        self._stop = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self.thread.start()

    async def _run(self) -> None:
        deadline = time.monotonic() + self.patience
        while True:
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{self.port}",
                                              subprotocols=SUBPROTOCOLS, open_timeout=2)
                break
            except (OSError, websockets.exceptions.WebSocketException):
                if time.monotonic() > deadline:
                    return
                await asyncio.sleep(0.1)
        self.connected.set()
        try:
            while not self._stop.is_set():
                try:
                    raw = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                if isinstance(raw, bytes):
                    op, sub, log_time = struct.unpack_from("<BIQ", raw)
                    assert op == 1  # message data
                    self.messages.append((self.channels[sub]["topic"], log_time,
                                          json.loads(raw[13:])))
                    continue
                msg = json.loads(raw)
                if msg["op"] == "serverInfo":
                    self.server_info = msg
                elif msg["op"] == "advertise":
                    new = [c for c in msg["channels"] if c["id"] not in self.channels]
                    self.channels.update({c["id"]: c for c in new})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in new]}))
        except websockets.exceptions.ConnectionClosed:
            pass
        finally:
            await ws.close()

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(timeout=10)

    def topics(self) -> set[str]:
        return {c["topic"] for c in self.channels.values()}

    def of(self, topic: str) -> list[tuple[int, dict]]:
        return [(t, m) for name, t, m in self.messages if name == topic]


def test_parse_address():
    assert parse_address("8765") == ("127.0.0.1", 8765)
    assert parse_address("0.0.0.0:0") == ("0.0.0.0", 0)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("", "x", "host:", "1:2:70000", ":", "-1"):
        with pytest.raises(CoopGVFError, match=r"--foxglove must be \[HOST:\]PORT"):
            parse_address(bad)


def test_a_stream_is_subscribed_and_decoded():
    system = load_scenario("paper-2d").build_system()
    live = LiveStream("127.0.0.1:0", system, "paper-2d", [1, 2])
    client = Client(live.port)
    try:
        assert client.connected.wait(10)
        deadline = time.monotonic() + 10
        while len(client.channels) < 9 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert client.topics() == {
            "/coopgvf/run_info", "/coopgvf/target/pose", "/coopgvf/edge_1_2/coordination_error",
            "/coopgvf/path",
            *(f"/coopgvf/agent_{a}/{n}" for a in (1, 2) for n in ("pose", "theta",
                                                                  "path_error"))}
        schemas = {c["topic"]: c["schemaName"] for c in client.channels.values()}
        assert schemas["/coopgvf/agent_1/pose"] == "foxglove.PoseInFrame"
        time.sleep(0.5)  # the subscriptions reach the server
        zeta = system.kinematics.initial_state()
        rng = np.random.default_rng(3)
        sent = []
        for k in range(5):
            t = 0.1 * k
            for a in (1, 2):
                x, v, th = rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1)
                live.agent(a, t, x, v, th, zeta)
                sent.append((a, t, x, v, th))
            live.target(t, zeta)
        live.target(1.2, zeta)  # a second later: the path again
        deadline = time.monotonic() + 10
        while len(client.messages) < 5 * (2 * 3 + 2) + 3 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        client.stop()
        live.close()
    path, form = system.field.path, system.formation
    for a, t, x, v, th in sent:
        ns = round(t * 1e9)
        (pose,) = [m for lt, m in client.of(f"/coopgvf/agent_{a}/pose") if lt == ns]
        p, q = pose["pose"]["position"], pose["pose"]["orientation"]
        assert [p["x"], p["y"], p["z"]] == pytest.approx([*x, 0.0])
        assert pose["timestamp"] == {"sec": ns // 10**9, "nsec": ns % 10**9}
        assert pose["frame_id"] == "map"
        yaw = 2 * math.atan2(q["z"], q["w"])  # along the velocity
        assert math.cos(yaw - math.atan2(v[1], v[0])) == pytest.approx(1.0)
        (theta,) = [m["data"] for lt, m in client.of(f"/coopgvf/agent_{a}/theta") if lt == ns]
        assert theta == pytest.approx(th)
        (error,) = [m["data"] for lt, m in client.of(f"/coopgvf/agent_{a}/path_error")
                    if lt == ns]
        moving = system.transform.forward(np.asarray(x), zeta, t)
        assert error == pytest.approx(float(np.linalg.norm(moving - path.evaluate(th))))
    for t in (0.1 * k for k in range(5)):
        ns = round(t * 1e9)
        th1, th2 = (s[4] for s in sent if s[1] == t)
        (c,) = [m["data"] for lt, m in client.of("/coopgvf/edge_1_2/coordination_error")
                if lt == ns]
        assert c == pytest.approx(th1 - th2 - float(form.offsets[0]))
        (target,) = [m for lt, m in client.of("/coopgvf/target/pose") if lt == ns]
        assert target["pose"]["position"]["x"] == pytest.approx(zeta[0])
    # the path in {I}, at most once a second: carried back into {P}, the points of f(theta)
    paths = client.of("/coopgvf/path")
    assert [lt for lt, _ in paths] == [0, 1_200_000_000]
    for lt, m in paths:
        pts = np.array([[q["position"]["x"], q["position"]["y"]] for q in m["poses"]])
        back = system.transform.forward(pts, zeta, lt / 1e9)
        theta = np.linspace(0, path.period, len(pts))
        np.testing.assert_allclose(back, path.evaluate(theta), atol=1e-9)


def test_a_taken_address_is_one_line(tmp_path):
    system = load_scenario("paper-2d").build_system()
    live = LiveStream("127.0.0.1:0", system)
    try:
        with pytest.raises(CoopGVFError, match=rf"--foxglove 127.0.0.1:{live.port}: cannot "):
            LiveStream(f"127.0.0.1:{live.port}", system)
    finally:
        live.close()


ROVERS = """name = "rovers-live"
description = "two rovers on an ellipse carried by a unicycle target"
dimension = 2
t_end = 10.0

[path]
kind = "ellipse"
a = 20.0
b = 10.0

[target]
kind = "unicycle"
position = [0.0, 0.0]
heading = "pi/4"
speed = "1"
turn_rate = "0.05*sin(0.1*t)"

[field]
k = [0.1, 0.1]
g = 1.0
k_c = 0.1

[[agents]]
position = [20.0, 10.0]
theta = 0.0
model = "unicycle"
v_min = 0.0
v_max = 4.0
turn_rate_max = 0.8
k_psi = 0.5

[[agents]]
position = [10.0, -20.0]
theta = 0.0
model = "unicycle"
v_min = 0.0
v_max = 4.0
turn_rate_max = 0.8
k_psi = 0.5

[[edges]]
between = [1, 2]
delta = "pi/2"
"""


@pytest.mark.slow
def test_fly_and_sitl_stream_live(tmp_path):
    """fly and sitl each with --foxglove; two clients subscribe while they fly; what they
    decode is the flight that fly records in results.nc."""
    import xarray as xr

    scenario = tmp_path / "rovers.toml"
    scenario.write_text(ROVERS)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        udp = s.getsockname()[1]
    fly_port, sitl_port = _tcp_port(), _tcp_port()
    out = tmp_path / "fly"
    fly = subprocess.Popen([*PY, "fly", str(scenario), "--mavlink", f"udpin:127.0.0.1:{udp}",
                            "--engage", "--duration", "6", "--out", str(out), "--wait", "10",
                            "--foxglove", f"127.0.0.1:{fly_port}"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    fly_client = Client(fly_port)
    try:
        assert fly_client.connected.wait(30), "fly served nothing on --foxglove"
        sitl_client = None
        sitl = subprocess.Popen([*PY, "sitl", str(scenario), "--mavlink",
                                 f"udpout:127.0.0.1:{udp}", "--speedup", "3", "--duration", "8",
                                 "--foxglove", str(sitl_port)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        sitl_client = Client(sitl_port)
        sitl_out = sitl.communicate(timeout=120)
        fly_out = fly.communicate(timeout=120)
    finally:
        for proc in (fly, locals().get("sitl")):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        fly_client.stop()
        if locals().get("sitl_client") is not None:
            sitl_client.stop()
    assert sitl.returncode == 0, sitl_out[1]
    assert fly.returncode in (0, 3), fly_out[1]
    # sitl: the vehicles' poses
    poses = sitl_client.of("/coopgvf/agent_1/pose")
    assert len(poses) > 20 and sitl_client.of("/coopgvf/agent_2/pose")
    stamps = [lt for lt, _ in poses]
    assert stamps == sorted(stamps)
    # fly: the recorded rows as they were flown, equal to results.nc
    with xr.open_dataset(out / "results.nc") as ds:
        t = ds["time"].values
        position = ds["position"].values
        theta = ds["theta"].values
    assert len(fly_client.of("/coopgvf/agent_1/theta")) >= len(t) - 1
    checked = 0
    for a in (1, 2):
        by_time = {lt: m for lt, m in fly_client.of(f"/coopgvf/agent_{a}/pose")}
        thetas = {lt: m["data"] for lt, m in fly_client.of(f"/coopgvf/agent_{a}/theta")}
        for k in range(len(t)):
            ns = round(float(t[k]) * 1e9)
            if ns not in by_time:
                continue
            p = by_time[ns]["pose"]["position"]
            assert [p["x"], p["y"]] == pytest.approx(position[k, a - 1], abs=1e-6)
            assert thetas[ns] == pytest.approx(theta[k, a - 1], abs=1e-9)
            checked += 1
    assert checked >= len(t)  # most samples of both agents
    # the coordination error once per time both ends were recorded, as in results.nc
    with xr.open_dataset(out / "results.nc") as ds:
        coordination = ds["coordination_error"].values[:, 0]
    errors = {lt: m["data"] for lt, m in fly_client.of("/coopgvf/edge_1_2/coordination_error")}
    assert len(errors) == len(fly_client.of("/coopgvf/edge_1_2/coordination_error"))
    for k in range(len(t)):
        assert errors[round(float(t[k]) * 1e9)] == pytest.approx(coordination[k], abs=1e-9)
    targets = [lt for lt, _ in fly_client.of("/coopgvf/target/pose")]
    assert len(targets) == len(set(targets)) >= len(t)  # once per time
    paths = [lt for lt, _ in fly_client.of("/coopgvf/path")]
    assert len(paths) >= 4 and min(np.diff(paths)) >= 1_000_000_000  # at most 1 Hz


@pytest.mark.parametrize("command", ["fly", "sitl"])
def test_a_bad_address_is_refused_before_anything(command, tmp_path, capsys):
    from coopgvf.cli import main

    out = tmp_path / "o"
    args = [command, "paper-2d", "--mavlink", "udpin:127.0.0.1:14999", "--foxglove",
            "host:99999"] + (["--out", str(out)] if command == "fly" else [])
    with pytest.raises(SystemExit) as exit_:  # argparse's exit, at the command line
        main(args)
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "coopgvf: error: argument --foxglove: must be [HOST:]PORT with a port 0-65535, got "
        f"'host:99999' (see 'coopgvf {command} --help')"]
    assert not out.exists()
