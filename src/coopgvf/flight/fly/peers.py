"""The theta of the other agents in ``coopgvf fly``: the newest of each, from this process's
agents or from the link, and the communication model's estimate of it.

A theta message from the link is held only if it passes :meth:`PeerBounds.fault`: it names an
agent of the scenario that is a neighbour of one of this process's agents, its ``thetadot``
is at most the rate bound ``R`` in size, its ``theta`` within ``R * t_sent + S`` of that
agent's initial theta, and its send time within ``[T - timeout, T + timeout]`` of the
receiver's clock ``T`` (the newest position of its vehicles; ``timeout`` the communication
model's, 1 s by default). ``R`` and ``S`` follow from the scenario (:meth:`PeerBounds.of`):
``S`` is the largest disagreement of the initial thetas on an edge,
``|theta_i(0) - theta_j(0) - delta_ij|``, and ``R = 10 r_0 + k_c D S`` with ``r_0`` the
largest ``|thetadot|`` of this process's agents at their start (the guidance without
neighbours) and ``D`` the largest sum of edge weights at an agent; ``R`` is at least 1 per
second. Every agent's consensus term moves its theta by at most ``k_c w (|theta_i -
theta_j - delta|)`` per second for each neighbour ``j``, so a held message moves it by no
more than a message inside these bounds can.
"""

from __future__ import annotations

from dataclasses import dataclass

from coopgvf.engine.communication import Communication
from coopgvf.flight.gate import Tally
from coopgvf.flight.theta import ThetaMessage, ThetaMessageError, decode

#: Broadcast rate of ``CGVF_THETA`` on the link without ``[communication]``, Hz.
THETA_RATE = 10.0
#: ``R`` is this many times the largest rate of this process's agents at their start.
RATE_FACTOR = 10.0
#: The source under which refused theta messages are counted.
PEERS = "peers"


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


@dataclass(frozen=True)
class PeerBounds:
    """What a theta message from the link may hold (see the module's notes)."""

    n_agents: int
    neighbours: frozenset[int]  # the scenario's agents that neighbour this process's
    theta0: tuple[float, ...]  # every agent's initial theta
    rate: float  # R, per second
    spread: float  # S
    window: float  # seconds either side of the receiver's clock

    @classmethod
    def of(cls, system, mine, controllers, rate0: float, timeout: float) -> PeerBounds:
        """The bounds of ``system`` for this process's agents ``mine`` (their controllers,
        the largest ``|thetadot|`` of theirs at the start, ``rate0``)."""
        fm = system.formation
        thetas = tuple(float(x) for x in system.thetas)
        spread, degree = 0.0, {}
        if fm is not None:
            for (i, j), d, w in zip(fm.edges, fm.offsets, fm.weights, strict=True):
                spread = max(spread, abs(thetas[i - 1] - thetas[j - 1] - float(d)))
                degree[i] = degree.get(i, 0.0) + abs(float(w))
                degree[j] = degree.get(j, 0.0) + abs(float(w))
        rate = RATE_FACTOR * abs(rate0) + float(system.k_c) * max(degree.values(),
                                                                   default=0.0) * spread
        neighbours = {j for a in mine for j in controllers[a].neighbours} - set(mine)
        return cls(system.n_agents, frozenset(neighbours), thetas, max(rate, 1.0), spread,
                   float(timeout))

    def fault(self, m: ThetaMessage, clock: float) -> tuple[str, str] | None:
        """``(reason, detail)`` if ``m`` is refused at the receiver's clock ``clock``."""
        who = f"a theta message of agent {m.agent}"
        if not 1 <= m.agent <= self.n_agents:
            return "unknown agent", f"{who} (the scenario's agents are 1..{self.n_agents})"
        if abs(m.thetadot) > self.rate:
            return ("thetadot out of range",
                    f"{who} with thetadot {m.thetadot:g} (at most {self.rate:g} in size)")
        if not abs(m.t_sent - clock) <= self.window:
            return ("send time out of window",
                    f"{who} sent at {m.t_sent:g} s, the receiver's clock at {clock:g} s "
                    f"(at most {self.window:g} s apart)")
        reach = self.rate * max(m.t_sent, 0.0) + self.spread + 1.0
        theta0 = self.theta0[m.agent - 1]
        if not abs(m.theta - theta0) <= reach:
            return ("theta out of range",
                    f"{who} with theta {m.theta:g} (within {reach:g} of its start, "
                    f"{theta0:g}, at {m.t_sent:g} s)")
        return None


def take_theta(msg, vehicles, thetas: Thetas, tally: Tally, bounds: PeerBounds) -> None:
    """Take a received ``DEBUG_FLOAT_ARRAY`` in: a theta message from a neighbour of this
    process's agents, inside :class:`PeerBounds`, is held, stamped with the receiver's clock
    (the newest vehicle time); anything else is counted (and reported) in ``tally``."""
    try:
        m = decode(msg)
    except ThetaMessageError as err:
        tally.refuse(PEERS, "malformed", f"a theta message: {err}")
        return
    if m is None:
        return
    if m.agent in vehicles:
        tally.ignore(PEERS, "this process's own agent")
        return
    clocks = [v.pos[0] for v in vehicles.values() if v.pos is not None]
    if not clocks:
        tally.ignore(PEERS, "before the receiver's clock started")
        return
    clock = max(clocks)
    fault = bounds.fault(m, clock)
    if fault is not None:
        tally.refuse(PEERS, *fault)
        return
    if m.agent not in bounds.neighbours:
        tally.ignore(PEERS, "not a neighbour")
        return
    thetas.received += 1
    thetas.put(m, clock)
