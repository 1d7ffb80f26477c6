"""coopgvf fly guiding multirotors and rovers (velocity setpoints) against coopgvf sitl's
kinematic test vehicles, over real UDP on loopback (127.0.0.1 only), and the pieces of it.

The two scenarios are the paper's (``paper-3d``, ``paper-2d-unicycle``) ten times larger and
ten times slower, at the sizes and speeds of small multirotors and rovers (a 41 m Lissajous
curve at 1-3 m/s, a 40 m ellipse at up to 4 m/s): ``sitl --speedup 5`` then keeps the
vehicle time that a loaded machine's pauses of the processes cost (a tenth of a second of wall
clock is half a second of flight) small against a lap.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.cli import main
from coopgvf.flight.link import ARDUCOPTER, ARDUROVER, PX4, modes_of
from coopgvf.scenario import load_text

PY = [sys.executable, "-m", "coopgvf.cli"]

QUAD = """name = "quad-lissajous"
description = "paper-3d ten times larger and slower: four multirotors at 1-3 m/s"
dimension = 3
t_end = 120.0

[path]
kind = "lissajous"
amplitude = [20.0, 10.0, 10.0]
frequency = [0.1, 0.1, 0.05]
phase = [0.0, "-pi/2", 0.0]

[target]
kind = "aircraft"
position = [0.0, 0.0, 10.0]
attitude = [0.0, 0.0, "pi/4"]
body_velocity = ["1 + 0.1*sin(0.1*t)", "0.1*cos(0.1*t)", "0.1*sin(0.1*t)"]
body_rates = [0.0, 0.0, 0.0]

[field]
k = [0.1, 0.1, 0.1]
g = 1.0
k_c = 0.5

[[agents]]
position = [10.0, 0.0, 0.0]
theta = 0.0
model = "integrator"
v_max = 5.0

[[agents]]
position = [10.0, 10.0, 0.0]
theta = 0.0
model = "integrator"
v_max = 5.0

[[agents]]
position = [-10.0, 0.0, 0.0]
theta = 0.0
model = "integrator"
v_max = 5.0

[[agents]]
position = [10.0, 0.0, 20.0]
theta = 0.0
model = "integrator"
v_max = 5.0

[[edges]]
between = [1, 2]
delta = "10*pi/6"

[[edges]]
between = [2, 3]
delta = "10*pi/6"

[[edges]]
between = [3, 4]
delta = "10*pi/6"
"""

ROVER = """name = "rover-ellipse"
description = "paper-2d-unicycle ten times larger and slower: two rovers at up to 4 m/s"
dimension = 2
t_end = 90.0

[path]
kind = "lissajous"
amplitude = [20.0, 10.0]
frequency = [0.1, 0.1]
phase = [0.0, "-pi/2"]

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
delta = "10*pi/4"
"""


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _scenario(tmp_path: Path, text: str) -> str:
    path = tmp_path / (load_text(text).name + ".toml")
    path.write_text(text)
    return str(path)


def _run(fly_cmds, sitl_cmd, timeout: float):
    """Start the fly processes, then sitl; their return codes and outputs."""
    flies = [subprocess.Popen([*PY, *c], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for c in fly_cmds]
    try:
        time.sleep(3.0)  # fly listens before the vehicles talk (imports and compilation)
        sitl = subprocess.run([*PY, *sitl_cmd], capture_output=True, text=True, timeout=timeout)
        outs = [f.communicate(timeout=120) for f in flies]
    finally:
        for f in flies:
            if f.poll() is None:
                f.kill()
                f.wait()
    assert sitl.returncode == 0, sitl.stderr
    assert [f.returncode for f in flies] == [0] * len(flies), outs
    return sitl.stdout + sitl.stderr, [err for _, err in outs]


def _pair(tmp_path, text: str, duration: float, *, fly_args=(), sitl_args=(),
          speedup: float = 5.0):
    port = _free_port()
    out = tmp_path / "fly"
    sitl, (err,) = _run(
        [["fly", _scenario(tmp_path, text), "--mavlink", f"udpin:127.0.0.1:{port}",
          "--duration", str(duration), "--out", str(out), "--wait", "10", *fly_args]],
        ["sitl", _scenario(tmp_path, text), "--mavlink", f"udpout:127.0.0.1:{port}",
         "--speedup", str(speedup), "--duration", str(duration + 2), *sitl_args],
        timeout=duration / speedup * 4 + 60)
    return json.loads((out / "summary.json").read_text()), err, sitl


def _mcap_counts(path: Path) -> dict[str, int]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, _ in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


# ------------------------------------------------------------------ the pieces, without links
class _Recorder:
    """A link that keeps what fly would send."""

    def __init__(self):
        self.sent = []
        self.mav = self

    def set_position_target_local_ned_send(self, *args):
        self.sent.append(args)


def _vehicle(kind: str, geo=(47.0, 8.0)):
    from coopgvf.flight.fly.vehicle import Vehicle

    v = Vehicle(1, None, None, 1, kind)
    v.geo = geo
    return v


def test_velocity_setpoints_are_ned_with_the_yaw_rate_of_the_turn():
    from coopgvf.flight.fly.commands import VELOCITY_MASK, VELOCITY_YAW_RATE_MASK, send_velocity
    from coopgvf.flight.link import mavutil
    from coopgvf.model.geodesy import LocalFrame

    ml = mavutil().mavlink
    frame = LocalFrame(47.0, 8.0, 500.0)
    link = _Recorder()
    # 2 m/s east, 1 m/s up (ENU) at the origin: NED (0, 2, -1)
    send_velocity(link, ml, _vehicle("integrator"), frame, 1.5, np.array([2.0, 0.0, 1.0]),
                  None)
    # a rover going north, turning counter-clockwise (left) at 0.3 rad/s: yaw rate -0.3
    send_velocity(link, ml, _vehicle("unicycle"), frame, 2.0, np.array([0.0, 3.0, 0.0]), 0.3)
    (ms, sysid, comp, mav_frame, mask, *rest), second = link.sent
    assert (ms, sysid, comp, mav_frame, mask) == (1500, 1, 1, ml.MAV_FRAME_LOCAL_NED,
                                                  VELOCITY_MASK)
    assert rest[3:6] == pytest.approx([0.0, 2.0, -1.0], abs=1e-12)
    # the rover's in MAV_FRAME_BODY_NED: vx = its speed (ArduRover drives backwards when vx < 0)
    assert second[3] == ml.MAV_FRAME_BODY_NED and second[4] == VELOCITY_YAW_RATE_MASK
    assert second[8:11] == pytest.approx((3.0, 0.0, 0.0), abs=1e-12)
    assert second[-1] == pytest.approx(-0.3)
    # the masks: velocity used (bits 3-5 clear), yaw rate used only in the second
    assert VELOCITY_MASK & 0b111000 == 0 and VELOCITY_MASK & (1 << 11)
    assert not VELOCITY_YAW_RATE_MASK & (1 << 11) and VELOCITY_YAW_RATE_MASK & (1 << 10)


def test_setpoints_are_clamped_to_the_model():
    from coopgvf.flight.fly.commands import setpoint
    from coopgvf.model.controller import Command
    from coopgvf.model.vehicles import IntegratorModel, UnicycleModel

    cmd = Command(np.array([6.0, 8.0, 0.0]), 10.0, 9.0, math.nan, math.nan, 0.0, 1.0, 0.0)
    u, rate = setpoint(cmd, IntegratorModel(v_max=5.0), "integrator", 0.0, 3)
    assert rate is None and u == pytest.approx([3.0, 4.0, 0.0])
    u, rate = setpoint(cmd, UnicycleModel(v_max=4.0, turn_rate_max=0.8), "unicycle",
                       math.pi / 2, 2)
    assert u == pytest.approx([0.0, 4.0, 0.0], abs=1e-12) and rate == pytest.approx(0.8)


def test_modes_by_firmware():
    assert modes_of(3, 2) is ARDUCOPTER and modes_of(3, 10) is ARDUROVER
    assert modes_of(12, 10) is PX4 and modes_of(12, 2) is PX4
    assert (ARDUCOPTER.numbers["GUIDED"], ARDUROVER.numbers["GUIDED"]) == (4, 15)
    assert PX4.numbers["OFFBOARD"] == 6 << 16 and PX4.guided == "OFFBOARD"
    assert PX4.from_request(*PX4.request("AUTO.RTL")) == "AUTO.RTL"


def _kinematic(text: str, agent: int = 1, autopilot: str = "ardupilot", timeout=None):
    from coopgvf.flight.sitl.vehicles import vehicles_of

    vs = vehicles_of(load_text(text), timeout, True, {agent}, autopilot)
    assert len(vs) == 1
    return vs[0]


class _Target:
    """A SET_POSITION_TARGET_LOCAL_NED as pymavlink decodes it."""

    def __init__(self, vn, ve, vd, yaw_rate=None):
        self.coordinate_frame = 1
        self.type_mask = 0b110111000111 if yaw_rate is None else 0b010111000111
        self.vx, self.vy, self.vz, self.yaw_rate = vn, ve, vd, yaw_rate or 0.0


def test_multirotor_test_vehicle_flies_the_setpoint_within_v_max_and_stops_on_timeout():
    tv = _kinematic(QUAD)
    start = tv.p.copy()
    tv.set_mode("GUIDED", "test")
    tv.on_position_target(_Target(3.0, 0.0, -4.0))  # north 3, up 4: 5 m/s, at v_max
    for _ in range(120):  # 1 s
        tv.outer()
        tv.advance()
    assert tv.p - start == pytest.approx([0.0, 3.0, 4.0], abs=1e-3)
    tv.on_position_target(_Target(30.0, 0.0, -40.0))  # 50 m/s asked: 5 m/s flown
    tv.outer()
    assert np.linalg.norm(tv.vel) == pytest.approx(5.0)
    for _ in range(round(3.1 * 120)):  # ArduPilot: no setpoint for 3 s stops, in GUIDED
        tv.outer()
        tv.advance()
    assert tv.mode == "GUIDED" and np.all(tv.vel == 0)
    assert "stopped (no setpoint for 3 s)" in tv.events[-1]


def _drive(tv, seconds: float, target=None, every: int = 1) -> None:
    for k in range(round(seconds / tv.dt)):
        if target is not None and k % every == 0:
            tv.on_position_target(target)
        tv.outer()
        tv.advance()


def test_rover_test_vehicle_turns_by_the_yaw_rate_and_px4_leaves_offboard():
    tv = _kinematic(ROVER, autopilot="px4")
    assert tv.mode == "AUTO.LOITER" and not tv.may_guide()  # no setpoints streaming yet
    hold = _Target(0.0, 0.0, 0.0, yaw_rate=0.0)
    tv.on_position_target(hold)
    assert not tv.may_guide()  # PX4: more than 1 s of setpoints first
    _drive(tv, 0.9, hold, every=12)  # 10 Hz for 0.9 s: not yet
    assert not tv.may_guide()
    _drive(tv, 0.2, hold, every=12)
    assert tv.may_guide()
    _drive(tv, 0.6)  # a gap of more than 0.5 s (below 2 Hz): the stream starts over
    assert not tv.may_guide()
    tv.on_position_target(hold)
    assert not tv.may_guide()
    _drive(tv, 1.1, hold, every=30)  # 4 Hz for 1.1 s
    assert tv.may_guide()
    tv.set_mode("OFFBOARD", "test")
    psi = tv.psi
    tv.on_position_target(_Target(2.0, 0.0, 0.0, yaw_rate=-0.2))  # NED yaw rate -0.2: left
    for _ in range(60):  # 0.5 s
        tv.outer()
        tv.advance()
    assert tv.psi - psi == pytest.approx(0.1)
    assert tv.speed == pytest.approx(2.0)
    for _ in range(round(1.1 * 120)):  # PX4 leaves OFFBOARD when setpoints stop
        tv.outer()  # (COM_OF_LOSS_T 1 s) for COM_OBL_RC_ACT's mode (0: POSCTL)
        tv.advance()
    assert tv.mode == "POSCTL" and tv.speed == 0
    assert "POSCTL (no setpoint for 1 s)" in tv.events[-1]


def test_px4_offboard_loss_action_is_the_parameter():
    from coopgvf.flight.sitl.vehicles import vehicles_of

    (tv,) = vehicles_of(load_text(ROVER), None, True, {1}, "px4",
                        params=[(1, "COM_OBL_RC_ACT", 3.0), (1, "COM_OF_LOSS_T", 2.0)])
    target = _Target(1.0, 0.0, 0.0, yaw_rate=0.0)
    _drive(tv, 1.2, target, every=12)
    tv.set_mode("OFFBOARD", "test")
    _drive(tv, 1.9)
    assert tv.mode == "OFFBOARD"
    _drive(tv, 0.2)
    assert tv.mode == "AUTO.RTL" and "no setpoint for 2 s" in tv.events[-1]


class _BodyTarget(_Target):
    def __init__(self, vx, vy, vd, yaw_rate=None):
        super().__init__(vx, vy, vd, yaw_rate)
        self.coordinate_frame = 8  # MAV_FRAME_BODY_NED


@settings(max_examples=30, deadline=None)
@given(heading=st.floats(-math.pi, math.pi), rate=st.floats(-0.5, 0.5))
def test_ardurover_takes_the_direction_from_the_sign_of_vx(heading, rate):
    """ArduRover GUIDED: a velocity with a yaw rate drives backwards when vx < 0, in LOCAL_NED
    too; in BODY_NED vx = speed drives forwards whatever the heading."""
    tv = _kinematic(ROVER)
    tv.psi = heading
    tv.set_mode("GUIDED", "test")
    n, e = 2.0 * math.sin(heading), 2.0 * math.cos(heading)  # along the heading, NED
    tv.on_position_target(_Target(n, e, 0.0, yaw_rate=-rate))
    tv.outer()
    reverse = n < 0
    assert (tv.speed < 0) == reverse and abs(tv.speed) == pytest.approx(2.0)
    assert tv.omega == pytest.approx(rate)
    tv.advance()
    assert (tv.reversed_steps > 0) == reverse
    body = _kinematic(ROVER)
    body.psi = heading
    body.set_mode("GUIDED", "test")
    body.on_position_target(_BodyTarget(2.0, 0.0, 0.0, yaw_rate=-rate))
    _drive(body, 0.5)
    assert body.speed == pytest.approx(2.0) and body.reversed_steps == 0
    assert body.psi - heading == pytest.approx(0.5 * rate, abs=1e-9)


def test_fly_refuses_what_it_cannot_guide(capsys):
    code = main(["fly", "paper-3d", "--mavlink", "udpin:127.0.0.1:1", "--set",
                 "agents.0.model=fixed-wing"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "one fly guides either fixed-wing aircraft or kinematic vehicles" in err


# ------------------------------------------------------------------ end to end, over loopback
@pytest.mark.slow
def test_multirotors_ardupilot_guided_end_to_end(tmp_path):
    summary, err, sitl = _pair(tmp_path, QUAD, 120.0, fly_args=["--engage"])
    fly = summary["fly"]
    m = fly["metrics"]
    assert fly["metrics_last_s"] == 60.0
    assert m["path_error_max_pct"] <= 3.0, m
    assert m["coordination_max_pct_lap"] <= 2.0, m
    assert min(fly["commands"].values()) > 1000  # streamed
    assert "agent 1: armed and GUIDED, guidance on" in err
    assert "vehicle 1 GUIDED (requested)" in sitl
    assert "SET_POSITION_TARGET_LOCAL_NED" in sitl and "SET_ATTITUDE_TARGET" not in sitl
    lat = fly["tick_to_send_ms"]
    assert 0 < lat["median"] <= lat["p99"] < 50.0
    from coopgvf.scenario.runner import load_run

    result = load_run(tmp_path / "fly")
    assert result.position.shape[1:] == (4, 3)
    assert result.t[-1] == pytest.approx(120.0)
    assert _mcap_counts(tmp_path / "fly" / "flight.mcap")["/coopgvf/agent_4/pose"] == len(
        result.t)


@pytest.mark.slow
def test_rovers_ardurover_guided_never_reverse(tmp_path):
    """The rovers' ellipse heads south half of each lap: ArduRover, which takes the direction
    from the sign of vx in every frame, would drive a LOCAL_NED velocity setpoint backwards
    there; fly's BODY_NED setpoints (vx = the speed) drive forwards all the way."""
    summary, err, sitl = _pair(tmp_path, ROVER, 80.0, fly_args=["--engage"])
    assert "agent 2: armed and GUIDED, guidance on" in err
    assert "vehicle 2 GUIDED (requested)" in sitl
    assert "drives in reverse" not in sitl
    from coopgvf.scenario.runner import load_run

    result = load_run(tmp_path / "fly")
    heading = np.asarray(result.extra["heading"][1])
    t = np.asarray(result.t)
    # each rover heads south (heading from east, counter-clockwise) for a good part of the run
    south = np.mean(np.sin(heading[t > 10]) < -0.5, axis=0)
    assert south.min() > 0.1, south
    m = summary["fly"]["metrics"]
    assert m["path_error_max_pct"] <= 3.0, m


@pytest.mark.slow
def test_rovers_px4_offboard_end_to_end_in_2d(tmp_path):
    # PX4 leaves OFFBOARD 1 s (vehicle time) after the last setpoint: at --speedup 5 that is
    # 0.2 s of wall clock, which a loaded test machine can pause a process for; 3 s here
    summary, err, sitl = _pair(tmp_path, ROVER, 120.0, fly_args=["--engage"],
                               sitl_args=["--autopilot", "px4", "--guided-timeout", "3"])
    fly = summary["fly"]
    m = fly["metrics"]
    assert m["path_error_max_pct"] <= 3.0, m
    assert m["coordination_max_pct_lap"] <= 2.0, m
    assert "waiting for OFFBOARD (requested, zero-velocity setpoints streaming)" in err
    assert "agent 2: armed and OFFBOARD, guidance on" in err
    assert "vehicle 2 OFFBOARD (requested)" in sitl
    from coopgvf.scenario.runner import load_run

    result = load_run(tmp_path / "fly")
    assert result.position.shape[1:] == (2, 2)
    assert np.all(np.isfinite(result.extra["heading"][1]))


@pytest.mark.slow
def test_px4_vehicles_get_nothing_without_engage(tmp_path):
    summary, err, sitl = _pair(tmp_path, ROVER, 8.0, sitl_args=["--autopilot", "px4"])
    assert set(summary["fly"]["commands"].values()) == {0}
    assert "waiting for OFFBOARD (it is in AUTO.LOITER; --engage requests it)" in err
    # no setpoint and no mode request (fly asks only for the telemetry rates it needs)
    assert "SET_POSITION_TARGET_LOCAL_NED" not in sitl and "OFFBOARD" not in sitl


@pytest.mark.slow
def test_one_fly_per_rover_writes_its_own_results(tmp_path):
    """One fly per vehicle (on board, --agent N), one sitl with a link to each: each fly
    writes results.nc (its agent), summary.json and flight.mcap, which plot and view read;
    the edge 1-2 between the two processes coordinates through the theta messages."""
    scenario = _scenario(tmp_path, ROVER)
    ports = [_free_port(), _free_port()]
    _run([["fly", scenario, "--mavlink", f"udpin:127.0.0.1:{p}", "--engage", "--duration",
           "60", "--out", str(tmp_path / f"fly{k + 1}"), "--wait", "10", "--agent", str(k + 1)]
          for k, p in enumerate(ports)],
         ["sitl", scenario, "--speedup", "5", "--duration", "62",
          *(a for p in ports for a in ("--mavlink", f"udpout:127.0.0.1:{p}"))], timeout=200)
    from coopgvf.scenario.runner import load_run

    finals = []
    for k in (1, 2):
        out = tmp_path / f"fly{k}"
        summary = json.loads((out / "summary.json").read_text())
        assert summary["fly"]["agents"] == [k]
        assert summary["fly"]["theta_messages_received_from_link"] > 300  # 10 Hz for 60 s
        result = load_run(out)
        assert result.position.shape[1:] == (1, 2)
        assert result.attrs["fly_agents"] == str(k)
        assert result.t[-1] == pytest.approx(60.0)
        counts = _mcap_counts(out / "flight.mcap")
        assert counts["/coopgvf/agent_1/pose"] == len(result.t)
        assert main(["plot", str(out)]) == 0 and (out / "figures" / "summary.png").is_file()
        assert main(["view", str(out)]) == 0 and (out / "view.html").is_file()
        finals.append(summary["fly"]["theta_final"][str(k)])
    # theta_1 - theta_2 - delta, from -27 at the start (both at theta 0, delta 10 pi / 4)
    assert abs(finals[0] - finals[1] - 10 * math.pi / 4) < 1.0, finals
