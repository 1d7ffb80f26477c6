"""A hostile MAVLink endpoint for the tests of ``coopgvf fly``'s gate (over loopback UDP).

:class:`FakeFleet` plays the vehicles of a scenario to a ``fly`` listening on ``udpin``: each
aircraft armed and in GUIDED (or held in CRUISE), flying straight from its initial position at
40 m/s, its telemetry at 50 Hz of vehicle time, ``speedup`` times faster than the wall clock.
``inject`` adds hostile packets at chosen vehicle times (telemetry with bad fields, clock jumps,
theta messages, floods, garbage). Everything ``fly`` sends back is recorded (``sent``) and
checked by :func:`check_commands`.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

os.environ["MAVLINK20"] = "1"
from coopgvf.flight.link import mavutil, roll_pitch
from coopgvf.flight.theta import ThetaMessage, encode
from coopgvf.model.geodesy import LocalFrame

ml = mavutil().mavlink
GUIDED, CRUISE = 15, 7
ARMED = ml.MAV_MODE_FLAG_SAFETY_ARMED | ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Injection:
    """Hostile packets at vehicle time ``t``: ``make(fleet, t)`` returns a list of
    ``(sysid, message)`` or raw ``bytes``."""

    t: float
    make: object
    done: bool = False
    wall: float = 0.0  # when it was sent (monotonic)


@dataclass
class FakeFleet:
    """The aircraft of a scenario as seen by ``fly`` (see the module's notes)."""

    system: object
    frame: LocalFrame
    port: int
    duration: float
    speedup: float = 10.0
    cruise: tuple[int, ...] = ()  # these vehicles stay in CRUISE (must get no guidance)
    key: bytes | None = None  # sign what the fleet sends
    injections: list = field(default_factory=list)
    offsets: dict = field(default_factory=dict)  # vehicle (0-based) -> clock offset, s
    sent: list = field(default_factory=list)  # every message fly sent: (wall, msg)
    packets: int = 0  # packets the fleet sent

    def __post_init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = ml.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        if self.key is not None:
            self.mav.signing.secret_key = self.key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 7
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        self.parser = ml.MAVLink(None)
        self.parser.robust_parsing = True
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def pack(self, sysid: int, msg, comp: int = 1, signed: bool = True) -> bytes:
        self.mav.srcSystem, self.mav.srcComponent = sysid, comp
        sign = self.mav.signing.sign_outgoing
        self.mav.signing.sign_outgoing = sign and signed
        try:
            raw = bytes(msg.pack(self.mav))
        finally:
            self.mav.signing.sign_outgoing = sign
        self.mav.seq = (self.mav.seq + 1) % 256
        return raw

    def send(self, data: bytes) -> None:
        self.packets += 1
        try:
            self.sock.sendto(data, ("127.0.0.1", self.port))
        except OSError:
            pass

    def state(self, i: int, t: float):
        """``(lat, lon, alt, (vn, ve, vd), yaw_ned)`` of vehicle ``i`` (0-based) at ``t``."""
        p0 = np.asarray(self.system.positions[i], dtype=float)
        psi = float(self.system.headings[i])
        v = 40.0 * np.array([math.cos(psi), math.sin(psi), 0.0])
        lat, lon, alt = (float(c) for c in self.frame.to_geodetic(p0 + v * t))
        return lat, lon, alt, (v[1], v[0], 0.0), (math.pi / 2 - psi) % (2 * math.pi) - math.pi

    def telemetry(self, i: int, t: float, hud: bool, hb: bool) -> list:
        lat, lon, alt, (vn, ve, vd), yaw = self.state(i, t)
        ms = round((t - self.offsets.get(i, 0.0)) * 1000)
        out = []
        if hb:
            mode = CRUISE if i + 1 in self.cruise else GUIDED
            out.append(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_FIXED_WING,
                                                    ml.MAV_AUTOPILOT_GENERIC, ARMED, mode,
                                                    ml.MAV_STATE_ACTIVE, 3))
        out.append(ml.MAVLink_global_position_int_message(
            ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000), round(alt * 1000),
            round(vn * 100), round(ve * 100), round(vd * 100), 0))
        out.append(ml.MAVLink_attitude_message(ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0))
        if hud:
            out.append(ml.MAVLink_vfr_hud_message(40.0, 40.0, 0, 50, alt, 0.0))
        return out

    def _receive(self) -> None:
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, OSError):
                return
            for msg in self.parser.parse_buffer(data) or []:
                self.sent.append((time.monotonic(), msg))

    def _run(self) -> None:
        n = self.system.n_agents
        dt = 0.02
        k = 0
        wall0 = time.monotonic()
        end = self.duration + 3.0
        while not self.stop.is_set():
            t = k * dt
            if t > end:
                self._receive()
                time.sleep(0.01)
                continue
            chunk = b""
            for i in range(n):
                for msg in self.telemetry(i, t, k % 5 == 0, k % 50 == 0):
                    chunk += self.pack(i + 1, msg)
            self.send(chunk)
            for inj in self.injections:
                if not inj.done and inj.t <= t:
                    inj.done, inj.wall = True, time.monotonic()
                    for item in inj.make(self, t):
                        self.send(item if isinstance(item, bytes) else self.pack(*item))
            self._receive()
            k += 1
            ahead = wall0 + k * dt / self.speedup - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(timeout=10)
        self._receive()
        self.sock.close()


def wait_listening(port: int, timeout: float = 60.0) -> None:
    """Wait until a process has bound ``port`` on 127.0.0.1 (``fly`` listening)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing listens on port {port}")


def theta_packet(fleet: FakeFleet, agent: int, theta: float, thetadot: float,
                 t_usec: int, sysid: int = 250, signed: bool = True) -> bytes:
    """A ``CGVF_THETA`` packet with any values (unchecked: ``encode`` refuses bad ones)."""
    m = encode(ThetaMessage(agent=1, theta=0.0, thetadot=0.0, t_sent=0.0))
    m.array_id, m.time_usec = agent, t_usec
    m.data = [float(np.float32(theta)), 0.0, float(np.float32(thetadot)), 1.0] + [0.0] * 54
    return fleet.pack(sysid, m, 191, signed=signed)


def check_commands(sent, vehicles, guided: set[int]) -> dict[str, int]:
    """Every message ``fly`` sent is finite and within the clamps (``vehicles``: the agents'
    models by system id), and only vehicles in ``guided`` got guidance; the counts by type.
    Beside the guidance, fly says what a ground station says: its HEARTBEAT, the telemetry
    rates it asks for (``SET_MESSAGE_INTERVAL``) and the parameters it reads."""
    counts: dict[str, int] = {}
    pitch_max = math.radians(25.0)  # the flight-path angle and the angle of attack
    for _, msg in sent:
        kind = msg.get_type()
        counts[kind] = counts.get(kind, 0) + 1
        assert kind in ("SET_ATTITUDE_TARGET", "COMMAND_LONG", "DEBUG_FLOAT_ARRAY",
                        "SET_POSITION_TARGET_LOCAL_NED", "HEARTBEAT", "PARAM_REQUEST_READ"), kind
        if kind == "SET_ATTITUDE_TARGET":
            assert msg.target_system in guided, msg
            q = list(msg.q)
            assert all(math.isfinite(c) for c in q), q
            assert abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-5, q
            roll, pitch = roll_pitch(q)
            model = vehicles[msg.target_system]
            assert abs(roll) <= model.bank_max + 1e-6, (roll, msg)
            assert abs(pitch) <= pitch_max + 1e-6, (pitch, msg)
            assert 0.0 <= msg.thrust <= 1.0, msg
        elif kind == "COMMAND_LONG" and msg.command == ml.MAV_CMD_DO_CHANGE_SPEED:
            assert msg.target_system in guided, msg
            model = vehicles[msg.target_system]
            assert math.isfinite(msg.param2), msg
            assert model.v_min - 1e-6 <= msg.param2 <= model.v_max + 1e-6, msg
        elif kind == "DEBUG_FLOAT_ARRAY":
            assert all(math.isfinite(c) for c in msg.data[:3]), msg
        elif kind == "COMMAND_LONG" and msg.command == ml.MAV_CMD_SET_MESSAGE_INTERVAL:
            assert msg.param1 in (30, 33, 74) and 0 < msg.param2 <= 1e6, msg
        elif kind == "COMMAND_LONG":
            assert msg.command == ml.MAV_CMD_DO_SET_MODE, msg
        elif kind == "HEARTBEAT":
            assert msg.type == ml.MAV_TYPE_GCS, msg
    return counts
