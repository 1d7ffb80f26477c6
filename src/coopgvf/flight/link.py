"""What ``coopgvf fly`` and ``coopgvf sitl`` share: pymavlink in MAVLink 2, links, modes.

Modes are the firmwares' own ``custom_mode`` numbers (``HEARTBEAT.custom_mode`` with
``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``), one :class:`Modes` table per firmware: ArduPlane,
ArduCopter, ArduRover (each its own numbers) and PX4 (``main_mode << 16 | sub_mode << 24``).
A vehicle's table follows from its ``HEARTBEAT`` (:func:`modes_of`: the ``autopilot`` and
``type`` fields). The test vehicles of :mod:`coopgvf.flight.sitl` use the same tables, so
that ``fly`` faces them and a real autopilot the same way.
"""

from __future__ import annotations

import os
import re
import select
import socket
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from coopgvf.errors import CoopGVFError

__all__ = ["ARDUCOPTER", "ARDUPLANE", "ARDUROVER", "PX4", "LinkError", "Modes", "Receiver",
           "check_url", "mavutil", "modes_of", "open_link", "quaternion", "roll_pitch"]


@dataclass(frozen=True)
class Modes:
    """The ``custom_mode`` numbers of one autopilot firmware, and which mode does what.

    Parameters
    ----------
    firmware : str
        ``"ArduPlane"``, ``"ArduCopter"``, ``"ArduRover"`` or ``"PX4"``.
    numbers : mapping
        Mode name -> ``HEARTBEAT.custom_mode``.
    guided, hold, rtl, loiter : str
        The mode that takes guidance (``GUIDED``; PX4 ``OFFBOARD``), the test vehicle's start
        mode, and the modes a geofence breach requests (``[safety] action``).
    px4 : bool
        PX4's encoding: ``custom_mode = main_mode << 16 | sub_mode << 24``, and
        ``MAV_CMD_DO_SET_MODE`` takes the main mode in ``param2``, the sub mode in ``param3``
        (ArduPilot: the mode number in ``param2``).

    Examples
    --------
    >>> PX4.name(6 << 16), PX4.request("AUTO.LOITER"), ARDUCOPTER.request("GUIDED")
    ('OFFBOARD', (4.0, 3.0), (4.0, 0.0))
    >>> PX4.from_request(6, 0), ARDUROVER.name(99)
    ('OFFBOARD', '99')
    """

    firmware: str
    numbers: Mapping[str, int]
    guided: str
    hold: str
    rtl: str
    loiter: str
    px4: bool = False

    def name(self, custom_mode: int) -> str:
        """The name of a ``custom_mode`` (its number as text when not in the table)."""
        for k, v in self.numbers.items():
            if v == int(custom_mode):
                return k
        return str(int(custom_mode))

    def request(self, mode: str) -> tuple[float, float]:
        """``(param2, param3)`` of ``MAV_CMD_DO_SET_MODE`` for ``mode``."""
        number = self.numbers[mode]
        if self.px4:
            return float((number >> 16) & 0xFF), float((number >> 24) & 0xFF)
        return float(number), 0.0

    def from_request(self, param2: float, param3: float) -> str | None:
        """The mode a ``MAV_CMD_DO_SET_MODE`` asks for, None if not in the table."""
        number = (int(param2) << 16 | int(param3) << 24) if self.px4 else int(param2)
        names = [k for k, v in self.numbers.items() if v == number]
        return names[0] if names else None


#: ArduPlane's modes used here.
ARDUPLANE = Modes("ArduPlane", {"CRUISE": 7, "RTL": 11, "LOITER": 12, "GUIDED": 15},
                  guided="GUIDED", hold="CRUISE", rtl="RTL", loiter="LOITER")
#: ArduCopter's: LOITER holds the position, GUIDED takes velocity setpoints.
ARDUCOPTER = Modes("ArduCopter", {"GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9},
                   guided="GUIDED", hold="LOITER", rtl="RTL", loiter="LOITER")
#: ArduRover's: HOLD stops, LOITER holds around a point, GUIDED takes velocity setpoints.
ARDUROVER = Modes("ArduRover", {"MANUAL": 0, "HOLD": 4, "LOITER": 5, "RTL": 11, "GUIDED": 15},
                  guided="GUIDED", hold="HOLD", rtl="RTL", loiter="LOITER")
#: PX4's (multicopter and rover): main modes POSCTL 3, AUTO 4 (sub LOITER 3, RTL 5, LAND 6),
#: OFFBOARD 6.
PX4 = Modes("PX4", {"POSCTL": 3 << 16, "AUTO.LOITER": 4 << 16 | 3 << 24,
                    "AUTO.RTL": 4 << 16 | 5 << 24, "AUTO.LAND": 4 << 16 | 6 << 24,
                    "OFFBOARD": 6 << 16},
            guided="OFFBOARD", hold="AUTO.LOITER", rtl="AUTO.RTL", loiter="AUTO.LOITER", px4=True)

#: ``MAV_TYPE`` numbers: fixed wing, ground rover and surface boat, and the multirotors
#: (quadrotor, coaxial, helicopter, hexa-, octo-, tricopter, dodeca-, decarotor).
_FIXED_WING, _ROVERS = 1, (10, 11)
_MULTIROTORS = (2, 3, 4, 13, 14, 15, 29, 35)


def modes_of(autopilot: int, mav_type: int) -> Modes | None:
    """The mode table of a vehicle from its ``HEARTBEAT``'s ``autopilot`` and ``type``.

    ``MAV_AUTOPILOT_PX4`` (12) gives :data:`PX4`; ``MAV_AUTOPILOT_ARDUPILOTMEGA`` (3), and
    ``MAV_AUTOPILOT_GENERIC`` (0), as ``sitl --ideal``'s aircraft report, give ArduPlane,
    ArduRover or ArduCopter by the vehicle type; anything else None.

    Examples
    --------
    >>> modes_of(3, 10).firmware, modes_of(0, 1).firmware, modes_of(12, 2).firmware
    ('ArduRover', 'ArduPlane', 'PX4')
    >>> modes_of(8, 2) is None
    True
    """
    if autopilot == 12:
        return PX4
    if autopilot not in (0, 3):
        return None
    if mav_type == _FIXED_WING:
        return ARDUPLANE
    if mav_type in _ROVERS:
        return ARDUROVER
    if mav_type in _MULTIROTORS:
        return ARDUCOPTER
    return None

_RCVBUF = 4 << 20
_URL = re.compile(r"^(udpin|udpout|udp|udpbcast|tcp|tcpin):([^:]+):(\d+)$")


class LinkError(CoopGVFError):
    """A MAVLink link cannot be opened or no vehicle answers on it."""


def mavutil() -> Any:
    """``pymavlink.mavutil`` speaking MAVLink 2 (``MAVLINK20=1`` set before its import).

    Examples
    --------
    >>> mavutil().mavlink.WIRE_PROTOCOL_VERSION
    '2.0'
    """
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as mu

    if mu.mavlink.WIRE_PROTOCOL_VERSION != "2.0":  # imported earlier without MAVLINK20
        mu.set_dialect(mu.current_dialect)
    return mu


def check_url(url: str) -> str:
    """Refuse a connection string pymavlink would misread, naming the rule.

    Accepted: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``udp:``, ``udpbcast:``, ``tcp:``,
    ``tcpin:`` (port 1-65535), and a serial device ``DEVICE,BAUD`` or a path under ``/dev``.

    Examples
    --------
    >>> check_url("udpin:127.0.0.1:14550")
    'udpin:127.0.0.1:14550'
    >>> check_url("udp-in:1")
    Traceback (most recent call last):
    ...
    coopgvf.flight.link.LinkError: --mavlink 'udp-in:1': expected udpin:HOST:PORT, \
udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial DEVICE,BAUD
    """
    m = _URL.match(url)
    if m is not None:
        if not 1 <= int(m.group(3)) <= 65535:
            raise LinkError(f"--mavlink {url!r}: the port must be 1-65535, got {m.group(3)}")
        return url
    if re.match(r"^/dev/\S+(,\d+)?$", url) or re.match(r"^[A-Za-z0-9_./\\-]+,\d+$", url):
        return url
    raise LinkError(f"--mavlink {url!r}: expected udpin:HOST:PORT, udpout:HOST:PORT, "
                    "tcp:HOST:PORT, tcpin:HOST:PORT or a serial DEVICE,BAUD")


def open_link(url: str, *, source_system: int, source_component: int) -> Any:
    """A pymavlink connection on ``url`` in MAVLink 2; one line on failure (port in use, ...)."""
    check_url(url)
    m = _URL.match(url)
    if m is not None and m.group(1) in ("udpin", "udp", "tcpin"):
        # bind once here: pymavlink leaks its socket when the bind fails
        kind = socket.SOCK_STREAM if m.group(1) == "tcpin" else socket.SOCK_DGRAM
        try:
            with socket.socket(socket.AF_INET, kind) as probe:
                probe.bind((m.group(2), int(m.group(3))))
        except OSError as err:
            raise LinkError(f"--mavlink {url!r}: cannot open it ({err.strerror or err})") from None
    mu = mavutil()
    try:
        conn = mu.mavlink_connection(url, source_system=int(source_system),
                                     source_component=int(source_component),
                                     autoreconnect=False)
    except OSError as err:
        raise LinkError(f"--mavlink {url!r}: cannot open it ({err.strerror or err})") from None
    except Exception as err:  # pymavlink raises bare Exceptions on some bad strings
        raise LinkError(f"--mavlink {url!r}: cannot open it ({err})") from None
    port = getattr(conn, "port", None)
    if isinstance(port, socket.socket):  # room for bursts while the process is not scheduled
        try:
            port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RCVBUF)
        except OSError:  # pragma: no cover - the system's limit stays
            pass
    return conn


class Receiver:
    """Every message that has arrived, at once: on UDP the datagrams are read from the socket
    (the link's ``recv``, which keeps the peer's address for the replies) and parsed by the
    link's own parser (several packets per datagram; pymavlink's
    ``recv_match`` costs several times more per message), on other links ``recv_match``.

    Parameters
    ----------
    conn
        A connection from :func:`open_link`.
    limit : int
        Most datagrams (or messages) read by one :meth:`poll`.
    """

    def __init__(self, conn, limit: int = 500):
        self.conn, self.limit = conn, int(limit)
        port = getattr(conn, "port", None)
        self.udp = isinstance(port, socket.socket) and port.type == socket.SOCK_DGRAM
        conn.mav.robust_parsing = True  # a corrupt packet is BAD_DATA, not an exception
        if self.udp:
            port.setblocking(False)

    def poll(self, timeout: float) -> list[Any]:
        """The messages that arrived, waiting up to ``timeout`` seconds for the first."""
        conn = self.conn
        if not self.udp:
            out = []
            msg = conn.recv_match(blocking=True, timeout=timeout)
            while msg is not None and len(out) < self.limit:
                out.append(msg)
                msg = conn.recv_match(blocking=False)
            if msg is not None:
                out.append(msg)
            return out
        sock = conn.port
        if timeout > 0 and not select.select([sock], [], [], timeout)[0]:
            return []
        out = []
        for _ in range(self.limit):
            data = conn.recv()  # one datagram, "" when none; keeps the peer's address
            if not data:
                break
            msgs = conn.mav.parse_buffer(data)
            if msgs:
                out.extend(msgs)
        return out


def quaternion(roll: float, pitch: float, yaw: float) -> list[float]:
    """``[w, x, y, z]`` of the ZYX Euler angles (MAVLink's attitude quaternion, NED).

    Examples
    --------
    >>> [round(c, 6) for c in roll_pitch(quaternion(0.3, -0.1, 2.0))]
    [0.3, -0.1]
    """
    import math

    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def roll_pitch(q) -> tuple[float, float]:
    """Roll and pitch (rad, NED) of a ``[w, x, y, z]`` quaternion."""
    import math

    w, x, y, z = (float(c) for c in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch
