"""coopgvf fly against coopgvf sitl over real UDP on loopback (127.0.0.1 only).

Every process is bounded: ``--duration`` of vehicle time, ``--wait`` on silent links and a
``timeout`` on every subprocess call.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coopgvf.cli import main
from coopgvf.flight.link import check_url, quaternion, roll_pitch
from coopgvf.scenario import builtin_text, load_scenario

# every test here flies JSBSim aircraft over loopback UDP (seconds to minutes)
pytestmark = pytest.mark.slow

PY = [sys.executable, "-m", "coopgvf.cli"]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pair(tmp_path: Path, duration: float, *, scenario: str = "escort-c172",
          fly_args=(), sitl_args=(), speedup: float = 10.0) -> tuple[dict, str, str]:
    """Run fly (udpin) and sitl (udpout) on one free port; the fly summary and both outputs."""
    port = _free_port()
    out = tmp_path / "fly"
    fly = subprocess.Popen(
        [*PY, "fly", scenario, "--mavlink", f"udpin:127.0.0.1:{port}", "--duration",
         str(duration), "--out", str(out), "--wait", "10", *fly_args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)  # fly listens before the vehicles talk (imports and compilation)
        sitl = subprocess.run(
            [*PY, "sitl", scenario, "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup",
             str(speedup), "--duration", str(duration + 2), *sitl_args],
            capture_output=True, text=True, timeout=duration / speedup * 4 + 60)
        _fly_out, fly_err = fly.communicate(timeout=120)
    finally:
        if fly.poll() is None:
            fly.kill()
            fly.wait()
    assert sitl.returncode == 0, sitl.stderr
    assert fly.returncode == 0, fly_err
    summary = json.loads((out / "summary.json").read_text())
    return summary, fly_err, sitl.stdout + sitl.stderr


def test_quaternion_and_urls():
    assert roll_pitch(quaternion(-0.4, 0.05, 5.0)) == pytest.approx((-0.4, 0.05), abs=1e-12)
    assert check_url("udpout:127.0.0.1:9") == "udpout:127.0.0.1:9"
    assert check_url("/dev/ttyACM0,57600") == "/dev/ttyACM0,57600"


def test_ideal_test_vehicle_falls_back_to_cruise_without_targets():
    from coopgvf.flight.sitl.vehicles import vehicles_of

    (tv, *others) = vehicles_of(load_scenario("escort-c172"), guided_timeout=0.5, armed=True,
                                ideal=True)
    try:
        tv.set_mode("GUIDED", "test")
        tv.on_attitude_target(quaternion(-0.2, 0.0, 0.0))  # 0.2 rad into a left turn
        assert tv.inner_commands()[1] == pytest.approx(0.2)
        for _ in range(round(0.6 / tv.plane.dt)):
            tv.step(*tv.inner_commands())
        assert tv.mode == "CRUISE"
        assert "no attitude target for 0.5 s" in tv.events[-1]
    finally:
        for v in (tv, *others):
            v.plane.close()


def test_fly_escort_end_to_end(tmp_path):
    """The issue's command pair, 200 s of vehicle time at 10x, and the MCAP read back."""
    summary, err, sitl = _pair(tmp_path, 200.0, fly_args=["--engage"])
    fly = summary["fly"]
    m = fly["metrics"]
    assert fly["metrics_last_s"] == 60.0
    assert m["path_error_max_pct"] <= 3.0, (m, err[-1500:], sitl[-1500:])
    assert m["coordination_max_pct_lap"] <= 2.0, m
    assert min(fly["commands"].values()) > 2000  # streamed, not a few commands
    lat = fly["tick_to_send_ms"]
    assert 0 < lat["median"] <= lat["p99"] < 50.0
    assert "GUIDED (requested)" in sitl
    # against ArduPlane's rules (the default sitl): never left GUIDED, and fly's ground-station
    # duties: heartbeats, the telemetry rates asked, speed commands only on change (<= 1 Hz)
    assert sitl.count(" CRUISE (") == sitl.count(" CRUISE (start)") == 4 and "RTL" not in sitl
    received = sitl.split("sitl: received ", 1)[1].split("\n", 1)[0]
    counts = {k: int(n) for k, n in re.findall(r"'(\w+)': (\d+)", received)}
    assert counts["HEARTBEAT"] >= 15  # 1 Hz of wall clock, on a 20 s flight
    assert counts["PARAM_REQUEST_READ"] >= 8  # AIRSPEED_MIN and _MAX of each aircraft
    assert counts["COMMAND_LONG"] <= 4 * (3 + 1 + 200)  # rates, GUIDED, <= 1 Hz of speed
    # results.nc holds the usual variables in vehicle time
    from coopgvf.scenario.runner import load_run

    result = load_run(tmp_path / "fly")
    # the height on the path: ArduPlane holds the pitch as an attitude (the mean height error
    # was -25 m when fly sent the flight-path angle), within 1 % of the path's size
    last = result.t >= result.t[-1] - 60.0
    f = result.path.evaluate_with_derivatives(np.asarray(result.theta)[last], 1)[0]
    dz = np.asarray(result.position_moving)[last][..., 2] - f[..., 2]
    from coopgvf.engine.flight_measures import path_size

    assert abs(float(dz.mean())) <= 0.01 * path_size(result), dz.mean()
    assert result.t[-1] == pytest.approx(200.0)
    assert np.all(np.diff(result.t) > 0)
    assert result.position.shape[1:] == (4, 3)
    # the MCAP file, read by Foxglove's own reader
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    with open(tmp_path / "fly" / "flight.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/coopgvf/agent_1/pose":
                assert decoded.header.frame_id
    assert counts["/coopgvf/agent_1/pose"] == len(result.t)
    assert counts["/coopgvf/agent_4/theta"] == len(result.t)


def test_fly_converges_with_20_percent_loss_both_ways(tmp_path):
    # at --speedup 5 (not 10): the test vehicles' 3 s guided timeout is 0.6 s of wall time, so
    # a loaded machine that delays fly's first commands does not make the aircraft leave GUIDED
    # before the loss is what the test measures
    summary, _err, sitl = _pair(tmp_path, 150.0, fly_args=["--engage"],
                               sitl_args=["--loss", "0.2", "--seed", "7"], speedup=5.0)
    m = summary["fly"]["metrics"]
    assert m["path_error_max_pct"] <= 3.0, m
    assert m["coordination_max_pct_lap"] <= 2.0, m
    sent, dropped = (int(x) for x in
                     sitl.split("sitl: 4 vehicles")[1].split(";")[1].split()[0:3:2])
    assert 0.17 < dropped / sent < 0.23


def test_a_silent_vehicle_is_no_longer_commanded(tmp_path):
    summary, err, _ = _pair(tmp_path, 40.0, fly_args=["--engage"], sitl_args=["--mute", "2:20"])
    fly = summary["fly"]
    assert fly["telemetry_lost"] == [2]
    assert "agent 2: no position for 1 s; not commanded" in err
    # its last command left within the timeout of its last position (wall clock)
    assert fly["last_command_after_last_position_s"]["2"] < 1.0
    assert fly["ticks"]["1"] == 40 * 50 + 1  # the others flew on to the end


def test_never_commanded_without_engage(tmp_path):
    summary, err, sitl = _pair(tmp_path, 10.0)
    fly = summary["fly"]
    assert set(fly["commands"].values()) == {0}
    assert "waiting for GUIDED (it is in CRUISE; --engage requests it)" in err
    assert "SET_ATTITUDE_TARGET" not in sitl and "GUIDED" not in sitl.replace("received", "")


def test_geofence_breach_requests_rtl(tmp_path):
    text = builtin_text("escort-c172") + (
        "\n[safety]\nradius = 5000.0\naltitude_min = 400.0\naltitude_max = 660.0\n")
    scenario = tmp_path / "fenced.toml"
    scenario.write_text(text)
    summary, err, sitl = _pair(tmp_path, 10.0, scenario=str(scenario), fly_args=["--engage"])
    assert "agent 1: left the altitude band [400, 660] m (z = 6" in err  # it starts at 670 m
    assert "vehicle 1 RTL (requested)" in sitl
    assert summary["fly"]["commands"]["1"] == 0
    assert summary["fly"]["commands"]["2"] > 0


@pytest.mark.parametrize("url, expected", [
    ("udp-in:127.0.0.1:1", "--mavlink 'udp-in:127.0.0.1:1': expected udpin:HOST:PORT"),
    ("udpin:127.0.0.1:70000", "the port must be 1-65535, got 70000"),
])
def test_bad_url_is_one_line(url, expected, capsys):
    assert main(["fly", "escort-c172", "--mavlink", url, "--duration", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err


def test_port_in_use_is_one_line(tmp_path, capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        code = main(["fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}",
                     "--out", str(tmp_path / "o"), "--wait", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "cannot open it (Address already in use)" in err


def test_no_vehicle_heard_is_one_line(tmp_path, capsys):
    port = _free_port()
    code = main(["fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}",
                 "--out", str(tmp_path / "o"), "--wait", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"no vehicle heard on udpin:127.0.0.1:{port} within 1 s" in err


def test_sigterm_stops_commanding_and_writes_the_logs(tmp_path):
    import signal

    port = _free_port()
    out = tmp_path / "fly"
    fly = subprocess.Popen(
        [*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}", "--engage",
         "--duration", "100", "--out", str(out), "--wait", "10"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sitl = None
    try:
        time.sleep(3.0)
        sitl = subprocess.Popen(
            [*PY, "sitl", "escort-c172", "--mavlink", f"udpout:127.0.0.1:{port}", "--speedup",
             "10", "--duration", "100"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        engaged = 0
        for line in fly.stderr:  # bounded: fly ends by itself after 100 s of flight
            engaged += "guidance on" in line
            if engaged == 4:
                break
        time.sleep(1.0)  # 10 s of guided flight
        assert fly.poll() is None
        fly.send_signal(signal.SIGTERM)
        _, err = fly.communicate(timeout=60)
        _sitl_out, sitl_err = sitl.communicate(timeout=60)
    finally:
        for p in (fly, sitl):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert fly.returncode == 130, err
    assert "fly: SIGTERM: stopped commanding" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fly"]["status"] == "interrupted"
    assert (out / "results.nc").is_file() and (out / "flight.mcap").is_file()
    # the vehicles, no longer commanded, loiter in GUIDED after their guided timeout (ArduPlane)
    assert sitl_err.count("loiters in GUIDED (no attitude target for 3 s)") == 4


def test_one_fly_per_pair_of_vehicles_coordinates_through_theta_messages(tmp_path):
    """Two fly processes (agents 1-2 and 3-4), one sitl with a link to each; the edge 2-3
    joins the two processes, so its coordination needs the CGVF_THETA messages that sitl
    forwards from one link to the other."""
    ports = [_free_port(), _free_port()]
    flies = [subprocess.Popen(
        [*PY, "fly", "escort-c172", "--mavlink", f"udpin:127.0.0.1:{port}", "--engage",
         "--duration", "60", "--out", str(tmp_path / f"fly{k}"), "--wait", "10",
         "--agent", str(2 * k + 1), "--agent", str(2 * k + 2)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for k, port in enumerate(ports)]
    try:
        time.sleep(4.0)
        sitl = subprocess.run(
            [*PY, "sitl", "escort-c172", "--speedup", "5", "--duration", "62",
             *(a for p in ports for a in ("--mavlink", f"udpout:127.0.0.1:{p}"))],
            capture_output=True, text=True, timeout=200)
        errs = [f.communicate(timeout=120)[1] for f in flies]
    finally:
        for f in flies:
            if f.poll() is None:
                f.kill()
                f.wait()
    assert sitl.returncode == 0, sitl.stderr
    assert [f.returncode for f in flies] == [0, 0], errs
    a, b = (json.loads((tmp_path / f"fly{k}" / "summary.json").read_text())["fly"]
            for k in range(2))
    assert a["theta_messages_received_from_link"] > 500, a  # 2 agents at 10 Hz for 60 s
    assert b["theta_messages_received_from_link"] > 500, b
    assert a["vehicle_time_final_s"]["2"] == b["vehicle_time_final_s"]["3"] == 60.0
    delta = 2 * np.pi / 0.065 / 4
    # theta_2 - theta_3 - delta: -7.0 at the start; at 60 s 0.47 when one fly guides all four
    # agents, 0.41 here, 1.73 when the two processes hear nothing of each other (measured)
    err = a["theta_final"]["2"] - b["theta_final"]["3"] - delta
    assert abs(err) < 1.0, (err, a, b)
    # each fly wrote the results of its own agents, which the readers of a run read
    from coopgvf.scenario.runner import load_run

    for k in range(2):
        result = load_run(tmp_path / f"fly{k}")
        assert result.position.shape[1:] == (2, 3)
        assert result.attrs["fly_agents"] == f"{2 * k + 1},{2 * k + 2}"
        assert len(result.coordination_error[0]) == 1  # the edge inside the pair
        assert (tmp_path / f"fly{k}" / "flight.mcap").is_file()


def test_one_fly_on_two_links(tmp_path):
    """A ground station with two radios, a sitl with two of the vehicles behind each: every
    vehicle is commanded on the link it is heard on."""
    ports = [_free_port(), _free_port()]
    out = tmp_path / "fly"
    fly = subprocess.Popen(
        [*PY, "fly", "escort-c172", "--engage", "--duration", "30", "--out", str(out),
         "--wait", "10", *(a for p in ports for a in ("--mavlink", f"udpin:127.0.0.1:{p}"))],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sitls = []
    try:
        time.sleep(3.0)
        for k, p in enumerate(ports):
            sitls.append(subprocess.Popen(
                [*PY, "sitl", "escort-c172", "--speedup", "5", "--duration", "32",
                 "--mavlink", f"udpout:127.0.0.1:{p}", "--agent", str(2 * k + 1),
                 "--agent", str(2 * k + 2)],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
        outs = [p.communicate(timeout=120) for p in sitls]
        _, err = fly.communicate(timeout=120)
    finally:
        for p in (fly, *sitls):
            if p.poll() is None:
                p.kill()
                p.wait()
    assert [p.returncode for p in sitls] == [0, 0], outs
    assert fly.returncode == 0, err
    summary = json.loads(out.joinpath("summary.json").read_text())["fly"]
    assert summary["urls"] == [f"udpin:127.0.0.1:{p}" for p in ports]
    assert min(summary["commands"].values()) > 100
    assert "sitl: 2 vehicles" in outs[0][0] and "sitl: 2 vehicles" in outs[1][0]
