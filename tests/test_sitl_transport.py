"""``coopgvf sitl``'s links: each vehicle numbers its own packets, as every autopilot does, so
that a receiver (MAVProxy, pymavlink's ``mavfile``) counts no loss on a perfect link and
counts the packets that ``--loss`` drops."""

from __future__ import annotations

from types import SimpleNamespace

from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.flight.link import mavutil
from coopgvf.flight.sitl.transport import Link


class _Conn:
    """A link that keeps the datagrams written to it."""

    def __init__(self, ml):
        self.mav = ml.MAVLink(None, 1, 1)
        self.datagrams: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.datagrams.append(bytes(data))


def _received(ml, conn):
    parser = ml.MAVLink(None)
    return [m for d in conn.datagrams for m in parser.parse_buffer(d) or []]


@settings(max_examples=20, deadline=None)
@given(order=st.lists(st.integers(1, 4), min_size=1, max_size=400),
       loss=st.sampled_from([0.0, 0.3]), seed=st.integers(0, 10))
def test_each_vehicle_numbers_its_own_packets(order, loss, seed):
    ml = mavutil().mavlink
    conn = _Conn(ml)
    link = Link([conn], loss, seed, {})
    vehicles = {i: SimpleNamespace(sysid=i, t=0.0) for i in range(1, 5)}
    for k, i in enumerate(order):
        link.send(vehicles[i], conn.mav.heartbeat_encode(1, 3, 0, k, 0))
        if k % 7 == 0:
            link.flush()
    link.flush()
    got = _received(ml, conn)
    assert len(got) == len(order) - link.dropped
    for i in vehicles:
        sent = [k for k, j in enumerate(order) if j == i]
        seqs = [m.get_seq() for m in got if m.get_srcSystem() == i]
        arrived = [m.custom_mode for m in got if m.get_srcSystem() == i]
        # the n-th packet vehicle i sent carries the number n mod 256, whether it arrived
        want = {k: n % 256 for n, k in enumerate(sent)}
        assert seqs == [want[c] for c in arrived]
        if loss == 0.0:
            assert seqs == [n % 256 for n in range(len(sent))]
