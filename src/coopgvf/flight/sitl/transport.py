"""The links of ``coopgvf sitl``: the packets of each step grouped in datagrams, their
sequence numbers, and the test features (seeded loss, muted vehicles); theta messages
forwarded between links."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.flight.gate import Tally
from coopgvf.flight.link import Receiver

if TYPE_CHECKING:
    from coopgvf.flight.sitl.aircraft import TestVehicle

#: Largest UDP datagram sent, bytes (below the usual 1500-byte MTU).
_DATAGRAM = 1400


class Link:
    """The connections with the test features: seeded loss both ways, muted vehicles.

    The packets of one JSBSim step are sent together, several MAVLink packets in one UDP
    datagram of at most :data:`_DATAGRAM` bytes, as autopilots do; ``--loss`` drops MAVLink
    packets one by one, before they are grouped. With several links every packet goes to
    each, and a ``DEBUG_FLOAT_ARRAY`` (the theta message) that arrives on one is forwarded to
    the others, as an autopilot routes it.
    """

    def __init__(self, conns, loss: float, seed: int, mute: dict[int, float], events=None):
        self.conns, self.loss, self.mute = list(conns), loss, mute
        self.events: list[str] = [] if events is None else events
        #: what was refused (commands out of range, unsigned packets), counted and reported
        self.tally = Tally(lambda text: self.events.append(f"sitl: {text}"))
        self.conn = self.conns[0]
        self.rng = np.random.default_rng(seed)
        self.sent = self.dropped = 0
        self.pending: list[bytes] = []
        #: the next sequence number of each vehicle (system id)
        self.seq: dict[int, int] = {}
        self.received: dict[str, int] = {}
        self.readers = [Receiver(c) for c in self.conns]

    def send(self, vehicle: TestVehicle, msg) -> None:
        if vehicle.t >= self.mute.get(vehicle.sysid, math.inf):
            return
        self.sent += 1
        # each vehicle numbers its own packets, as every autopilot does (a receiver counts
        # the gaps of each system's sequence as lost packets); a packet lost by --loss still
        # took its number
        seq = self.seq.get(vehicle.sysid, 0)
        self.seq[vehicle.sysid] = (seq + 1) % 256
        if self.loss and self.rng.random() < self.loss:
            self.dropped += 1
            return
        mav = self.conn.mav
        mav.srcSystem, mav.srcComponent, mav.seq = vehicle.sysid, 1, seq
        self.pending.append(bytes(msg.pack(mav)))

    def _write(self, data: bytes, skip=None) -> None:
        for c in self.conns:
            if c is not skip:
                c.write(data)

    def flush(self) -> None:
        chunk = b""
        for packet in self.pending:
            if chunk and len(chunk) + len(packet) > _DATAGRAM:
                self._write(chunk)
                chunk = b""
            chunk += packet
        if chunk:
            self._write(chunk)
        self.pending.clear()

    def receive(self):
        for conn, reader in zip(self.conns, self.readers, strict=True):
            for msg in reader.poll(0.0):
                if self.loss and self.rng.random() < self.loss:
                    continue
                kind = msg.get_type()
                self.received[kind] = self.received.get(kind, 0) + 1
                if kind == "DEBUG_FLOAT_ARRAY" and len(self.conns) > 1:
                    self._write(bytes(msg.get_msgbuf()), skip=conn)
                yield msg
