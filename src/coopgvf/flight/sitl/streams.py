"""The telemetry streams of a ``coopgvf sitl`` vehicle: which messages are due at a step, at
a default rate (``sitl --rate``, 4 Hz: the stream rate an ArduPilot sends behind MAVProxy)
or at the interval a ground station asked for with ``MAV_CMD_SET_MESSAGE_INTERVAL``
(ArduPilot ``GCS_MAVLINK::handle_command_set_message_interval``; ``param1`` the message id,
``param2`` the interval in microseconds, -1 to stop it, 0 for its default)."""

from __future__ import annotations

import math

#: The messages a test vehicle streams, by MAVLink id.
STREAMED = {33: "GLOBAL_POSITION_INT", 30: "ATTITUDE", 74: "VFR_HUD"}
#: The default stream rate, Hz of vehicle time.
DEFAULT_RATE = 4.0


class Streams:
    """The intervals and next times of one vehicle's streamed messages."""

    def __init__(self, rate: float, dt: float):
        self.default, self.dt = 1.0 / rate, dt
        self.interval = {name: self.default for name in STREAMED.values()}
        self.due = {name: 0.0 for name in STREAMED.values()}

    def set_interval(self, msg_id: float, interval_us: float) -> bool:
        """Apply a ``SET_MESSAGE_INTERVAL``; False if the message is not streamed here or the
        interval is not -1, 0 or positive (then nothing changes)."""
        name = STREAMED.get(int(msg_id)) if float(msg_id).is_integer() else None
        if name is None or not math.isfinite(interval_us) or (
                interval_us < 0 and interval_us != -1):
            return False
        if interval_us == -1:
            self.interval[name] = math.inf
        elif interval_us == 0:
            self.interval[name] = self.default
        else:  # at most one a physics step
            self.interval[name] = max(interval_us * 1e-6, self.dt)
        return True

    def wanted(self, t: float) -> set[str]:
        """The messages due at vehicle time ``t`` (and their next times set)."""
        out = set()
        eps = 0.25 * self.dt
        for name, every in self.interval.items():
            if math.isfinite(every) and t + eps >= self.due[name]:
                out.add(name)
                nxt = self.due[name] + every
                self.due[name] = nxt if nxt > t + eps else t + every
        return out
