"""The theta of the other agents in ``coopgvf fly``: the newest of each, from this process's
agents or from the link, and the communication model's estimate of it."""

from __future__ import annotations

from coopgvf.engine.communication import Communication
from coopgvf.flight.fly.events import say
from coopgvf.flight.theta import ThetaMessage, ThetaMessageError, decode

#: Broadcast rate of ``CGVF_THETA`` on the link without ``[communication]``, Hz.
THETA_RATE = 10.0


class Thetas:
    """The newest ``(theta, thetadot, t_sent, t_received)`` from each agent, estimated by the
    communication model's rule."""

    def __init__(self, comm: Communication):
        self.comm = comm
        self.held: dict[int, tuple[float, float, float, float]] = {}
        self.received = 0

    def put(self, m: ThetaMessage, t_received: float) -> None:
        old = self.held.get(m.agent)
        if old is not None and m.t_sent < old[2]:
            return  # older than the one held
        self.held[m.agent] = (m.theta, m.thetadot, m.t_sent, t_received)

    def known(self, t: float, neighbours) -> dict[int, float]:
        out = {}
        for j in neighbours:
            h = self.held.get(j)
            if h is None or t - h[3] > self.comm.timeout:
                continue
            theta, rate, sent, _ = h
            out[j] = theta + rate * (t - sent) if self.comm.estimator == "extrapolate" else theta
        return out


def take_theta(msg, vehicles, thetas: Thetas, events) -> None:
    """Take a received ``DEBUG_FLOAT_ARRAY`` in: a theta message from an agent that is not
    this process's is held, stamped with the newest vehicle time."""
    try:
        m = decode(msg)
    except ThetaMessageError as err:
        say(events, f"ignored a theta message: {err}")
        return
    if m is not None and m.agent not in vehicles:
        thetas.received += 1
        thetas.put(m, max((v.pos[0] for v in vehicles.values() if v.pos is not None),
                          default=0.0))
