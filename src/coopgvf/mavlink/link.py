"""What ``coopgvf fly`` and ``coopgvf sitl`` share: pymavlink in MAVLink 2, links, modes.

Modes are ArduPlane's ``custom_mode`` numbers (``HEARTBEAT.custom_mode`` with
``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``), which the test vehicle of :mod:`coopgvf.mavlink.sitl`
uses too, so that ``fly`` faces it and an ArduPlane the same way.
"""

from __future__ import annotations

import os
import re
import select
import socket
from typing import Any

from coopgvf.errors import CoopGVFError

__all__ = ["MODES", "MODE_NAMES", "LinkError", "Receiver", "check_url", "mavutil", "open_link",
           "quaternion", "roll_pitch"]

#: ArduPlane's ``custom_mode`` numbers of the modes used here.
MODES = {"CRUISE": 7, "RTL": 11, "LOITER": 12, "GUIDED": 15}
MODE_NAMES = {v: k for k, v in MODES.items()}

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
    coopgvf.mavlink.link.LinkError: --mavlink 'udp-in:1': expected udpin:HOST:PORT, \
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
