"""The theta exchange message over MAVLink 2: encode, decode, and a round trip over real UDP."""

from __future__ import annotations

import os
import socket

os.environ["MAVLINK20"] = "1"  # before pymavlink.mavutil is first imported: MAVLink 2

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavutil

from coopgvf.flight.theta import (
    NAME,
    ThetaMessage,
    ThetaMessageError,
    decode,
    encode,
    pack,
)


@settings(max_examples=300, deadline=None)
@given(theta=st.floats(-1e9, 1e9), thetadot=st.floats(-1e3, 1e3),
       t_sent=st.floats(0, 1e6), agent=st.integers(1, 65535))
def test_round_trip_through_bytes(theta, thetadot, t_sent, agent):
    raw = pack(ThetaMessage(agent, theta, thetadot, t_sent), source_system=7)
    (msg,) = mavutil.mavlink.MAVLink(None).parse_buffer(raw)
    back = decode(msg)
    assert back.agent == agent
    # the float32 pair holds ~48 bits (and float32's smallest step, 1.4e-45, near zero)
    assert abs(back.theta - theta) <= 4e-15 * abs(theta) + 1.5e-45
    assert back.thetadot == pytest.approx(thetadot, rel=6e-8, abs=1e-37)
    assert abs(back.t_sent - t_sent) <= 0.5e-6 + 1e-9
    assert msg.get_srcSystem() == 7 and msg.get_srcComponent() == 191


def test_theta_far_beyond_float32_precision():
    theta = 2.0**30 + 0.123456789  # a float32 alone keeps nothing after the point
    back = decode(encode(ThetaMessage(1, theta, 1.0, 3600.0)))
    assert abs(float(np.float32(theta)) - theta) > 0.1
    assert abs(back.theta - theta) < 1e-6


def test_packet_is_mavlink2_and_short():
    raw = pack(ThetaMessage(3, 1.0, 1.0, 1.0), source_system=3, seq=300)
    assert raw[0] == 0xFD  # MAVLink 2 magic
    assert raw[4] == 300 % 256  # sequence number
    assert int.from_bytes(raw[7:10], "little") == 350  # DEBUG_FLOAT_ARRAY
    assert len(raw) == 48


def test_other_messages_are_not_theta_messages():
    common = mavutil.mavlink
    other = common.MAVLink_debug_float_array_message(0, b"OTHER", 1, [1.0] * 58)
    heartbeat = common.MAVLink_heartbeat_message(1, 3, 0, 0, 0, 3)
    assert decode(other) is None and decode(heartbeat) is None and decode(None) is None


def test_foreign_layouts_are_refused():
    common = mavutil.mavlink
    wrong_version = common.MAVLink_debug_float_array_message(
        0, NAME.encode(), 1, [1.0, 0.0, 1.0, 2.0] + [0.0] * 54)
    with pytest.raises(ThetaMessageError, match=r"format version 2\.0"):
        decode(wrong_version)
    agent0 = common.MAVLink_debug_float_array_message(0, NAME.encode(), 0,
                                                      [1.0, 0.0, 1.0, 1.0] + [0.0] * 54)
    with pytest.raises(ThetaMessageError, match="agent number 0"):
        decode(agent0)
    nan = common.MAVLink_debug_float_array_message(0, NAME.encode(), 1,
                                                   [float("nan"), 0.0, 1.0, 1.0] + [0.0] * 54)
    with pytest.raises(ThetaMessageError, match="theta nan"):
        decode(nan)


@pytest.mark.parametrize("message, match", [
    (ThetaMessage(0, 1.0, 1.0, 0.0), "agent must be an integer from 1 to 65535, got 0"),
    (ThetaMessage(65536, 1.0, 1.0, 0.0), "got 65536"),
    (ThetaMessage(True, 1.0, 1.0, 0.0), "got True"),
    (ThetaMessage(1, float("inf"), 1.0, 0.0), "theta must be finite"),
    (ThetaMessage(1, 1.0, 1e38, 0.0), "thetadot must be finite and at most 1e"),
    (ThetaMessage(1, 1.0, 1.0, -0.5), "t_sent must be >= 0 s, got -0.5"),
    (ThetaMessage(1, "x", 1.0, 0.0), "theta must be a number, got 'x'"),
])
def test_invalid_values_are_refused(message, match):
    with pytest.raises(ThetaMessageError, match=match):
        encode(message)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_round_trip_over_udp_on_loopback():
    port = free_port()
    receiver = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
    senders = [mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=i,
                                          source_component=191) for i in (1, 2)]
    try:
        assert receiver.WIRE_PROTOCOL_VERSION == "2.0"
        sent = [ThetaMessage(1, 12.25, 0.98, 10.0), ThetaMessage(2, 11.5, 1.02, 10.05),
                ThetaMessage(1, 12.35, 0.99, 10.1)]
        for m in sent:
            link = senders[m.agent - 1]
            link.mav.heartbeat_send(1, 3, 0, 0, 0)  # telemetry on the same link
            link.mav.send(encode(m))
        got = []
        while len(got) < len(sent):
            msg = receiver.recv_match(blocking=True, timeout=5)
            assert msg is not None, f"only {len(got)} of {len(sent)} theta messages arrived"
            theta = decode(msg)
            if theta is not None:
                assert msg.get_srcSystem() == theta.agent
                got.append(theta)
        assert [g.agent for g in got] == [1, 2, 1]
        for g, m in zip(got, sent, strict=True):
            assert abs(g.theta - m.theta) <= 4e-15 * abs(m.theta)
            assert g.thetadot == pytest.approx(m.thetadot, rel=6e-8)
            assert g.t_sent == pytest.approx(m.t_sent, abs=1e-6)
    finally:
        receiver.close()
        for s in senders:
            s.close()


def test_a_ground_station_sends_for_every_agent_under_its_own_system_id():
    port = free_port()
    receiver = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
    station = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                         source_component=190)
    try:
        for agent in (1, 2, 3):
            station.mav.send(encode(ThetaMessage(agent, float(agent), 1.0, 5.0)))
        got = []
        while len(got) < 3:
            msg = receiver.recv_match(type="DEBUG_FLOAT_ARRAY", blocking=True, timeout=5)
            assert msg is not None
            assert msg.get_srcSystem() == 255
            got.append(decode(msg).agent)
        assert got == [1, 2, 3]
    finally:
        receiver.close()
        station.close()
