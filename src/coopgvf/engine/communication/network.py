"""The channel and receiver model: directed links, held messages, the queue in flight.

Used by :func:`coopgvf.engine.communication.run.simulate_with_communication`; not public.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.communication.log import (
    DELIVERED,
    DISCARDED,
    IN_FLIGHT,
    LOST,
    STALE,
    CommunicationLog,
)

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.communication.config import Communication
    from coopgvf.engine.system import CooperativeSystem


class Network:
    """Runtime state: directed links, the message each receiver holds, the queue in flight."""

    def __init__(self, system: CooperativeSystem, comm: Communication, step: float):
        self.comm, self.step = comm, step
        self.tol = 1e-9 * step
        n = system.n_agents
        self.n_agents = n
        fm = system.formation
        self.formation = fm
        senders, receivers, edge, sign = [], [], [], []
        if fm is not None and system.k_c:
            for k, (i, j) in enumerate(fm.edges):
                # the receiver's own theta enters as theta_tail (sign +1) or theta_head (-1)
                senders += [j - 1, i - 1]
                receivers += [i - 1, j - 1]
                edge += [k, k]
                sign += [1.0, -1.0]
        self.sender = np.array(senders, dtype=np.intp)
        self.receiver = np.array(receivers, dtype=np.intp)
        self.edge = np.array(edge, dtype=np.intp)
        self.sign = np.array(sign)
        n_links = len(senders)
        self.n_links = n_links
        self.weight = fm.weights[self.edge] if n_links else np.zeros(0)
        self.offset = fm.offsets[self.edge] if n_links else np.zeros(0)
        self.links = tuple((int(s) + 1, int(r) + 1) for s, r in zip(senders, receivers,
                                                                    strict=True))
        self.has = np.zeros(n_links, dtype=bool)
        self.m_theta = np.zeros(n_links)
        self.m_thetadot = np.zeros(n_links)
        self.m_sent = np.zeros(n_links)
        self.m_received = np.zeros(n_links)
        self.live = np.zeros(n_links, dtype=bool)  # continuous: sender's true theta is used
        self.mask = np.zeros(n_links, dtype=bool)
        self.agent_on = np.ones(n, dtype=bool)
        self.edge_on = np.ones(fm.n_edges if fm is not None else 0, dtype=bool)
        phase_ss, link_ss = np.random.SeedSequence(comm.seed).spawn(2)
        self.rng = np.random.default_rng(link_ss)
        self.every = 0
        self.phase = np.zeros(n, dtype=np.int64)
        if comm.period is not None:
            self.every = round(comm.period / step)
            if comm.stagger:
                self.phase = np.random.default_rng(phase_ss).integers(0, self.every, size=n)
        self.queue: list[tuple[float, int]] = []
        # the log, as lists of columns
        self.col_link: list[int] = []
        self.col_sent: list[float] = []
        self.col_arrival: list[float] = []
        self.col_applied: list[float] = []
        self.col_theta: list[float] = []
        self.col_thetadot: list[float] = []
        self.col_status: list[int] = []

    # -- estimates and the consensus term -------------------------------------------------
    def consensus(self, tau: float, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """``c_i = -sum_j a_ij (theta_i - theta_j_hat(tau) - Delta_ij)`` over heard links."""
        if self.comm.estimator == "extrapolate":
            held = self.m_theta + self.m_thetadot * (tau - self.m_sent)
        else:
            held = self.m_theta
        hat = np.where(self.live, theta[self.sender], held)
        own = theta[self.receiver]
        pos = self.sign > 0
        # e = theta_tail - theta_head - Delta_ij, with the neighbour's theta estimated
        err = np.where(pos, own, hat) - np.where(pos, hat, own) - self.offset
        contrib = np.where(self.mask, -self.sign * (self.weight * err), 0.0)
        return np.bincount(self.receiver, weights=contrib, minlength=self.n_agents)

    def update_mask(self, t: float) -> None:
        heard = self.has & (t - self.m_received <= self.comm.timeout + self.tol)
        on = self.edge_on[self.edge] if self.n_links else np.zeros(0, dtype=bool)
        self.mask = on & (self.live | heard)

    # -- schedules ------------------------------------------------------------------------
    def schedule(self, t: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        agents = self.comm.active_agents(self.n_agents, t, self.tol)
        edges = (
            self.comm.active_edges(self.formation, t, self.tol)
            if self.formation is not None
            else self.edge_on
        )
        return agents, edges

    def hold_live(self, t: float, theta, thetadot, leaving: NDArray[np.bool_]) -> None:
        """Continuous mode: links from agents that leave keep their last values."""
        rows = self.live & leaving[self.sender]
        s = self.sender[rows]
        self.has[rows] = True
        self.m_theta[rows] = theta[s]
        self.m_thetadot[rows] = thetadot[s]
        self.m_sent[rows] = t
        self.m_received[rows] = t

    def set_activity(self, agents, edges) -> None:
        self.agent_on, self.edge_on = agents, edges
        if self.comm.continuous and self.n_links:
            self.live = agents[self.sender] & edges[self.edge]

    # -- messages -------------------------------------------------------------------------
    def broadcast(self, s: int, t: float, theta, thetadot) -> None:
        if not self.every or not self.n_links:
            return
        due = (s >= self.phase) & ((s - self.phase) % self.every == 0) & self.agent_on
        rows = np.flatnonzero(due[self.sender] & self.edge_on[self.edge])
        if len(rows) == 0:
            return
        draws = self.rng.random((len(rows), 2))
        comm = self.comm
        for k, (u_loss, u_jit) in zip(rows, draws, strict=True):
            index = len(self.col_link)
            sender = self.sender[k]
            self.col_link.append(int(k))
            self.col_sent.append(t)
            self.col_theta.append(float(theta[sender]))
            self.col_thetadot.append(float(thetadot[sender]))
            self.col_applied.append(np.nan)
            if u_loss < comm.loss:
                self.col_arrival.append(np.nan)
                self.col_status.append(LOST)
                continue
            arrival = t + comm.delay + comm.jitter * u_jit
            self.col_arrival.append(arrival)
            self.col_status.append(IN_FLIGHT)
            heapq.heappush(self.queue, (arrival, index))

    def deliver(self, t: float) -> bool:
        """Process the messages arrived by ``t``; True if any was processed."""
        any_done = False
        while self.queue and self.queue[0][0] <= t + self.tol:
            _, index = heapq.heappop(self.queue)
            any_done = True
            k = self.col_link[index]
            self.col_applied[index] = t
            if not self.agent_on[self.receiver[k]]:
                self.col_status[index] = DISCARDED
            elif self.has[k] and self.col_sent[index] < self.m_sent[k]:
                self.col_status[index] = STALE
            else:
                self.col_status[index] = DELIVERED
                self.has[k] = True
                self.m_theta[k] = self.col_theta[index]
                self.m_thetadot[k] = self.col_thetadot[index]
                self.m_sent[k] = self.col_sent[index]
                self.m_received[k] = self.col_arrival[index]
        return any_done

    def log(self) -> CommunicationLog:
        settings = self.comm.settings()
        status = np.array(self.col_status, dtype=np.int8)
        arrival = np.array(self.col_arrival, dtype=float)
        arrival[status == IN_FLIGHT] = np.nan
        return CommunicationLog(
            links=self.links,
            link=np.array(self.col_link, dtype=np.int64),
            t_sent=np.array(self.col_sent, dtype=float),
            t_received=arrival,
            t_applied=np.array(self.col_applied, dtype=float),
            theta=np.array(self.col_theta, dtype=float),
            thetadot=np.array(self.col_thetadot, dtype=float),
            status=status,
            settings=settings,
        )
