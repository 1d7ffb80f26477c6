"""The theta exchange over MAVLink 2: one agent's ``(theta, thetadot, t_sent)`` per message.

The coordination term of each agent needs its neighbours' virtual coordinates. Over a MAVLink
link every agent broadcasts, at the ``[communication] rate`` of its scenario (at the controller
rate when communication is continuous), the message the communication model
(:mod:`coopgvf.engine.communication`) describes: ``(theta_j, thetadot_j, t_sent)``. Receivers pass
what arrives to the same model (extrapolate or hold, timeout).

The message is the standard ``DEBUG_FLOAT_ARRAY`` (id 350, MAVLink 2 only) of ``common.xml``:

==============  ============  =====================================================
field           type          content
==============  ============  =====================================================
``name``        ``char[10]``  ``"CGVF_THETA"`` (:data:`NAME`): what the array is
``array_id``    ``uint16``    the agent number, 1 to 65535 (the ``[[agents]]`` order)
``time_usec``   ``uint64``    ``t_sent``: the time of the value, microseconds
``data[0]``     ``float``     ``theta`` rounded to float32 (``hi``)
``data[1]``     ``float``     ``theta - hi`` rounded to float32 (``lo``)
``data[2]``     ``float``     ``thetadot`` (per second)
``data[3]``     ``float``     format version, 1 (:data:`FORMAT_VERSION`)
==============  ============  =====================================================

- **Why this message.** An autopilot routes a message it can parse: ArduPilot processes a
  message without ``target_system`` field and forwards it to its other links on which it has
  heard a system (its MAVLink routing rules), and PX4 forwards on instances with forwarding
  on. ``DEBUG_FLOAT_ARRAY`` is in ``common.xml``, which ArduPilot's and PX4's dialects
  include, and it has no target fields: a companion computer's message reaches the telemetry
  radio, and a neighbour's reaches the companion, unchanged. A message of a custom dialect
  would not: an autopilot checks each packet's checksum with the ``CRC_EXTRA`` of its message
  id, which it knows only for its own dialect, and drops the others. ``NAMED_VALUE_FLOAT``
  holds one float32 and a 32-bit millisecond time, so ``theta``, its rate and the time would
  need three messages that can be lost separately. ``DEBUG_FLOAT_ARRAY`` carries them
  atomically, with the agent number in ``array_id``, so that one ground station that flies
  every vehicle (its own system id) and an on-board ``fly`` per vehicle (the vehicle's system
  id) send the same message.
- **Precision.** ``theta`` grows by about one unit per second of flight, more than a float32
  can hold to the coordination's accuracy for long. It is sent as a pair of float32s
  ``hi + lo``, which holds about 48 bits: the error is below ``4e-15 |theta|`` (plus float32's
  smallest step, 1.4e-45, near zero), e.g. 4e-11 rad after 10,000 units. ``thetadot`` is a
  float32 (relative error 6e-8). MAVLink 2 trims the trailing zeros of the array: the packet
  is 48 bytes (61 signed), 1.9 kB/s for four agents at 10 Hz.
- **Time.** ``t_sent`` is the time at which ``theta`` held that value, on the clock on which
  ``fly`` runs the controllers. Receivers compare it with their own clock (extrapolation,
  timeout), so every sender and receiver of a formation must share that clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from coopgvf.errors import CoopGVFError

__all__ = [
    "FORMAT_VERSION",
    "MAX_AGENT",
    "NAME",
    "ThetaMessage",
    "ThetaMessageError",
    "decode",
    "encode",
    "pack",
]

#: ``DEBUG_FLOAT_ARRAY.name`` of a theta message (exactly 10 characters: no terminator).
NAME = "CGVF_THETA"
#: ``data[3]``: the layout of ``data`` described above.
FORMAT_VERSION = 1
#: The largest agent number ``array_id`` (uint16) holds.
MAX_AGENT = 65535
#: ``|theta|`` above which the float32 pair would overflow.
_MAX_THETA = 1e37
_DATA_LENGTH = 58


class ThetaMessageError(CoopGVFError):
    """A theta message cannot be encoded (invalid values) or decoded (a foreign layout)."""


@dataclass(frozen=True)
class ThetaMessage:
    """One agent's virtual coordinate, its rate and the time they refer to.

    Parameters
    ----------
    agent
        The agent's number, from 1.
    theta
        Its virtual coordinate.
    thetadot
        The rate sent with it (per second; see :mod:`coopgvf.engine.communication`).
    t_sent
        The time of the value, seconds, on the clock the formation shares (>= 0).
    """

    agent: int
    theta: float
    thetadot: float
    t_sent: float


def _mavlink2():
    """pymavlink's MAVLink 2 ``common`` dialect (independent of ``MAVLINK20``)."""
    from pymavlink.dialects.v20 import common

    return common


def _split(theta: float) -> tuple[float, float]:
    """``(hi, lo)``, float32 values with ``hi + lo`` = ``theta`` to about 48 bits."""
    hi = np.float32(theta)
    lo = np.float32(theta - float(hi))
    return float(hi), float(lo)


def encode(message: ThetaMessage) -> Any:
    """The ``DEBUG_FLOAT_ARRAY`` message of ``message`` (send it with ``link.mav.send``).

    Raises
    ------
    ThetaMessageError
        If the agent number is not in 1..65535, a value is not finite, ``|theta|`` or
        ``|thetadot|`` exceeds 1e37, or ``t_sent`` is negative.

    Examples
    --------
    >>> msg = encode(ThetaMessage(agent=2, theta=1234.5678901234, thetadot=1.0, t_sent=12.5))
    >>> msg.get_type(), msg.name, msg.array_id, msg.time_usec
    ('DEBUG_FLOAT_ARRAY', 'CGVF_THETA', 2, 12500000)
    >>> back = decode(msg)
    >>> back.agent, abs(back.theta - 1234.5678901234) < 1e-11, back.t_sent
    (2, True, 12.5)
    """
    agent = message.agent
    if isinstance(agent, bool) or not isinstance(agent, int | np.integer) or not (
            1 <= agent <= MAX_AGENT):
        raise ThetaMessageError(f"agent must be an integer from 1 to {MAX_AGENT}, got {agent!r}")
    for name in ("theta", "thetadot", "t_sent"):
        value = getattr(message, name)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ThetaMessageError(f"{name} must be a number, got {value!r}") from None
        if not math.isfinite(number) or abs(number) > _MAX_THETA:
            raise ThetaMessageError(
                f"{name} must be finite and at most {_MAX_THETA:g} in size, got {value!r}")
    if float(message.t_sent) < 0:
        raise ThetaMessageError(f"t_sent must be >= 0 s, got {message.t_sent!r}")
    hi, lo = _split(float(message.theta))
    data = [hi, lo, float(np.float32(message.thetadot)), float(FORMAT_VERSION)]
    data += [0.0] * (_DATA_LENGTH - len(data))
    return _mavlink2().MAVLink_debug_float_array_message(
        time_usec=round(float(message.t_sent) * 1e6), name=NAME.encode("ascii"),
        array_id=int(agent), data=data)


def decode(msg: Any) -> ThetaMessage | None:
    """The theta message a received pymavlink message holds, or None if it is another message.

    Any message other than a ``DEBUG_FLOAT_ARRAY`` named :data:`NAME` gives None (the link
    carries telemetry and other debug arrays too).

    Raises
    ------
    ThetaMessageError
        If the message is named :data:`NAME` but has another format version, agent number 0
        or values that are not finite.
    """
    if msg is None or msg.get_type() != "DEBUG_FLOAT_ARRAY":
        return None
    name = msg.name
    if isinstance(name, bytes):
        name = name.decode("ascii", errors="replace")
    if name.rstrip("\x00") != NAME:
        return None
    data = list(msg.data)
    version = data[3] if len(data) > 3 else None
    if version != FORMAT_VERSION:
        raise ThetaMessageError(
            f"{NAME} message of agent {msg.array_id} has format version {version!r}; this "
            f"coopgvf reads version {FORMAT_VERSION}")
    if msg.array_id < 1:
        raise ThetaMessageError(f"{NAME} message with agent number {msg.array_id} (from 1)")
    theta, thetadot = float(data[0]) + float(data[1]), float(data[2])
    if not (math.isfinite(theta) and math.isfinite(thetadot)):
        raise ThetaMessageError(
            f"{NAME} message of agent {msg.array_id} holds theta {theta}, thetadot {thetadot}")
    return ThetaMessage(agent=int(msg.array_id), theta=theta, thetadot=thetadot,
                        t_sent=int(msg.time_usec) / 1e6)


def pack(message: ThetaMessage, source_system: int, source_component: int = 191,
         seq: int = 0) -> bytes:
    """The MAVLink 2 packet of ``message`` as bytes, for a socket without pymavlink's links.

    ``source_component`` defaults to 191, ``MAV_COMP_ID_ONBOARD_COMPUTER``.

    Examples
    --------
    >>> raw = pack(ThetaMessage(1, 0.5, 1.0, 0.0), source_system=1)
    >>> raw[0] == 0xFD, len(raw)  # MAVLink 2 magic; the trailing zeros of data are trimmed
    (True, 48)
    """
    common = _mavlink2()
    mav = common.MAVLink(None, srcSystem=int(source_system), srcComponent=int(source_component))
    mav.seq = int(seq) % 256
    return bytes(encode(message).pack(mav))
