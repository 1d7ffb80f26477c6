"""Imperfect communication of the virtual coordinates: sampled, delayed, lossy messages.

The consensus term of math.md section 5 assumes that agent ``i`` knows every neighbour's
``theta_j`` at every instant. Here each agent broadcasts, at a fixed rate, a message
``(theta_j, thetadot_j, t_sent)``; every directed link ``j -> i`` of the communication graph
loses it with probability ``loss`` or delivers it ``delay`` (plus a uniform ``jitter``) later.
Agent ``i`` keeps the newest message received from each neighbour and uses the estimate::

    extrapolate (default):  theta_j_hat(t) = theta_j + thetadot_j (t - t_sent)
    hold:                   theta_j_hat(t) = theta_j

The rate a message carries is by default the sender's path-following rate ``chi_theta_j``
(``thetadot="guidance"``: its thetadot without its own consensus correction ``k_c c_j``,
about ``(-1)^n`` once on the path), which removes the drift a held value lags by;
``thetadot="total"`` sends the whole ``thetadot_j``, whose consensus part, extrapolated over
the message's age, overshoots when ``k_c`` times the age is of order 1 (the paper's 3-D case
with ``k_c = 5`` diverges at 5 Hz with no loss; docs/communication.md).

in ``c_i = -sum_j a_ij (theta_i - theta_j_hat - Delta_ij)``, over the neighbours heard within
``timeout`` (a neighbour not heard for longer is left out of the sum until heard again).
Agents can drop out (stop moving and broadcasting) and rejoin; the set of active edges can
switch on a schedule.

The run is a fixed-step RK4 loop (:func:`simulate_with_communication`). Communication events
happen at step boundaries:

1. dropouts, rejoins and topology switches take effect at the first step boundary at or after
   their time;
2. messages that arrived by the boundary are processed in order of arrival (a message older
   than the one held, which jitter can cause, is ignored; a message to an inactive agent is
   discarded), so a delay that is not a multiple of the step is rounded up to the next
   boundary for use, while the log keeps the true arrival time;
3. agents whose broadcast is due send ``(theta_i, thetadot_i, t)``, with ``thetadot_i`` from
   the right-hand side at the boundary (see above); zero-delay messages are used at once;
4. the neighbours heard within ``timeout`` are fixed for the step, and the estimates are
   evaluated at each RK4 stage's time (extrapolation) from the messages held at the boundary.

The broadcast period must be a whole multiple of the step. Random draws come from
``numpy.random.default_rng`` streams spawned from ``seed`` (one for broadcast phases, one for
the links), drawn in a fixed order (by step, then link), so a seed fixes the run.
``rate=None`` (``"continuous"``) with no delay, jitter or loss uses the true ``theta_j`` at
every stage, so it reproduces :func:`coopgvf.simulation.simulate` with ``method="rk4"``.
"""

from __future__ import annotations

import dataclasses
import heapq
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError, SimulationError
from coopgvf.result import SimulationResult, build_result

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx
    import xarray

    from coopgvf.coordination import Formation
    from coopgvf.scenario.models import Scenario
    from coopgvf.simulation import CooperativeSystem

__all__ = [
    "ESTIMATORS",
    "STATUS_NAMES",
    "THETADOTS",
    "Communication",
    "CommunicationLog",
    "Dropout",
    "TopologySwitch",
    "communication_log_to_xarray",
    "run_scenario",
    "simulate_with_communication",
]

#: How a receiver turns the last message into an estimate of the sender's theta.
ESTIMATORS = ("extrapolate", "hold")
#: Which rate a message carries: the sender's path-following rate ``chi_theta`` (its
#: thetadot without its own consensus correction) or its whole ``thetadot``.
THETADOTS = ("guidance", "total")
#: The fate of a message, as stored in :attr:`CommunicationLog.status` (index = code).
STATUS_NAMES = ("delivered", "lost", "stale", "discarded", "in_flight")
_DELIVERED, _LOST, _STALE, _DISCARDED, _IN_FLIGHT = range(5)


@dataclass(frozen=True)
class Dropout:
    """Agent ``agent`` (numbered from 1) is inactive from ``leave`` until ``rejoin`` (s).

    ``rejoin=None``: it never comes back. While inactive an agent neither moves (its position
    and theta are frozen) nor broadcasts, and messages sent to it are discarded.
    """

    agent: int
    leave: float
    rejoin: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.agent, bool) or not isinstance(self.agent, int | np.integer):
            raise CoopGVFError(f"dropout agent must be an agent number, got {self.agent!r}")
        leave = float(self.leave)
        if not np.isfinite(leave) or leave < 0:
            raise CoopGVFError(f"dropout leave time must be finite and >= 0 s, got {self.leave!r}")
        if self.rejoin is not None:
            rejoin = float(self.rejoin)
            if not np.isfinite(rejoin) or rejoin <= leave:
                raise CoopGVFError(
                    f"dropout of agent {self.agent}: rejoin = {self.rejoin!r} s must be after "
                    f"leave = {leave:g} s"
                )
            object.__setattr__(self, "rejoin", rejoin)
        object.__setattr__(self, "agent", int(self.agent))
        object.__setattr__(self, "leave", leave)


@dataclass(frozen=True)
class TopologySwitch:
    """From ``time`` (s) on, only ``edges`` (pairs of agents, either orientation) are active.

    The edges must be edges of the system's :class:`~coopgvf.coordination.Formation`, which
    gives their offsets and weights. Before the first switch every edge is active.
    """

    time: float
    edges: tuple[tuple[int, int], ...]

    def __post_init__(self) -> None:
        t = float(self.time)
        if not np.isfinite(t) or t < 0:
            raise CoopGVFError(f"topology switch time must be finite and >= 0 s, got {self.time!r}")
        edges = []
        for e in self.edges:
            if len(e) != 2:
                raise CoopGVFError(f"a topology edge must name two agents, got {e!r}")
            edges.append((int(e[0]), int(e[1])))
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "edges", tuple(edges))


def _nonneg(value: float, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0:
        raise CoopGVFError(f"{name} must be a finite number >= 0 seconds, got {value!r}")
    return v


class Communication:
    """How the agents exchange their ``theta``: rate, delay, loss, estimator, schedules.

    Parameters
    ----------
    rate : float or "continuous" or None
        Broadcast rate of every agent, Hz (the period ``1 / rate`` must be a whole multiple
        of the integration step). ``None`` or ``"continuous"``: neighbours' values are known
        at every instant (then ``delay``, ``jitter`` and ``loss`` must be 0).
    delay : float
        Latency of every link, s.
    jitter : float
        Extra latency drawn uniformly in ``[0, jitter]`` per message, s.
    loss : float
        Probability that a message on a link is lost, independently per link and message.
    seed : int
        Seed of the random draws (losses, jitter, broadcast phases).
    estimator : {"extrapolate", "hold"}
        ``theta_j + thetadot_j * age`` (default) or the last value as received.
    thetadot : {"guidance", "total"}
        The rate a message carries (and extrapolation uses): ``"guidance"`` (default), the
        sender's path-following rate ``chi_theta_j``, i.e. its ``thetadot`` without its own
        consensus correction ``k_c c_j``; or ``"total"``, the whole ``thetadot_j``.
        Extrapolating the consensus correction over a message's age overshoots when
        ``k_c`` times the age is of order 1: the paper's 3-D case (``k_c = 5``) diverges at
        5 Hz with ``"total"`` and no loss (docs/communication.md).
    timeout : float
        A neighbour not heard for longer than this (s) is left out of the consensus sum.
    dropouts : sequence of Dropout or (agent, leave, rejoin)
        Agents leaving and rejoining; intervals of one agent must not overlap.
    topology : sequence of TopologySwitch or (time, edges)
        Switches of the set of active edges, in increasing time.
    stagger : bool
        Give each agent a random broadcast phase (a whole number of steps within the period)
        instead of broadcasting all together at ``k / rate``.

    Examples
    --------
    >>> comm = Communication(5.0, delay=0.1, loss=0.2, seed=1)
    >>> comm.period, comm.continuous, comm.estimator
    (0.2, False, 'extrapolate')
    >>> Communication(None).continuous
    True
    """

    def __init__(
        self,
        rate: float | str | None = None,
        delay: float = 0.0,
        *,
        jitter: float = 0.0,
        loss: float = 0.0,
        seed: int = 0,
        estimator: str = "extrapolate",
        thetadot: str = "guidance",
        timeout: float = 1.0,
        dropouts: Sequence[Dropout | Sequence[Any]] = (),
        topology: Sequence[TopologySwitch | Sequence[Any]] = (),
        stagger: bool = False,
    ):
        if rate is None or (isinstance(rate, str) and rate.strip().lower() == "continuous"):
            self.rate: float | None = None
        elif isinstance(rate, str | bool):
            raise CoopGVFError(f"rate must be a number of Hz or 'continuous', got {rate!r}")
        else:
            r = float(rate)
            if not np.isfinite(r) or r <= 0:
                raise CoopGVFError(f"rate must be a finite number > 0 Hz, got {rate!r}")
            self.rate = r
        self.delay = _nonneg(delay, "delay")
        self.jitter = _nonneg(jitter, "jitter")
        p = float(loss)
        if not 0.0 <= p <= 1.0:
            raise CoopGVFError(f"loss must be a probability between 0 and 1, got {loss!r}")
        self.loss = p
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise CoopGVFError(f"seed must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        if estimator not in ESTIMATORS:
            raise CoopGVFError(
                f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}"
            )
        self.estimator = estimator
        if thetadot not in THETADOTS:
            raise CoopGVFError(f"thetadot must be one of {', '.join(THETADOTS)}, got {thetadot!r}")
        self.thetadot = thetadot
        to = float(timeout)
        if not to > 0:
            raise CoopGVFError(f"timeout must be > 0 seconds, got {timeout!r}")
        self.timeout = to
        self.stagger = bool(stagger)
        self.dropouts = tuple(d if isinstance(d, Dropout) else Dropout(*d) for d in dropouts)
        self.topology = tuple(
            s if isinstance(s, TopologySwitch) else TopologySwitch(*s) for s in topology
        )
        if self.continuous and (self.delay or self.jitter or self.loss):
            raise CoopGVFError(
                "continuous communication has no delay, jitter or loss; give a broadcast rate "
                f"(Hz) to model them (got delay = {self.delay:g}, jitter = {self.jitter:g}, "
                f"loss = {self.loss:g})"
            )
        times = [s.time for s in self.topology]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise CoopGVFError(f"topology switch times must increase strictly, got {times}")
        by_agent: dict[int, list[Dropout]] = {}
        for d in self.dropouts:
            by_agent.setdefault(d.agent, []).append(d)
        for agent, ds in by_agent.items():
            ds.sort(key=lambda d: d.leave)
            for a, b in zip(ds, ds[1:], strict=False):
                if a.rejoin is None or b.leave < a.rejoin:
                    raise CoopGVFError(
                        f"dropouts of agent {agent} overlap (leave {a.leave:g} s, rejoin "
                        f"{a.rejoin} s and leave {b.leave:g} s)"
                    )

    # -- properties -----------------------------------------------------------------------
    @property
    def continuous(self) -> bool:
        """True when neighbours' values are known at every instant (no rate)."""
        return self.rate is None

    @property
    def period(self) -> float | None:
        """Broadcast period ``1 / rate`` (s), None when continuous."""
        return None if self.rate is None else 1.0 / self.rate

    def settings(self) -> dict[str, Any]:
        """The parameters as plain numbers and strings (for result attributes)."""
        return {
            "rate_hz": "continuous" if self.rate is None else self.rate,
            "delay_s": self.delay,
            "jitter_s": self.jitter,
            "loss": self.loss,
            "seed": self.seed,
            "estimator": self.estimator,
            "thetadot": self.thetadot,
            "timeout_s": self.timeout,
            "stagger": int(self.stagger),
            "dropouts": "; ".join(
                f"agent {d.agent}: {d.leave:g}-{'end' if d.rejoin is None else f'{d.rejoin:g}'} s"
                for d in self.dropouts
            ),
            "topology": "; ".join(
                f"{s.time:g} s: " + " ".join(f"{i}-{j}" for i, j in s.edges)
                for s in self.topology
            ),
        }

    # -- checks against a system ----------------------------------------------------------
    def check(self, system: CooperativeSystem, step: float) -> None:
        """Refuse settings that do not fit ``system`` or the integration ``step``.

        Raises
        ------
        CoopGVFError
            For a dropout naming an unknown agent, a topology edge that is not an edge of the
            formation, or a broadcast period that is not a whole multiple of ``step``.
        """
        n = system.n_agents
        for k, d in enumerate(self.dropouts):
            if not 1 <= d.agent <= n:
                raise CoopGVFError(
                    f"dropouts.{k}.agent: there is no agent {d.agent}; agents are numbered "
                    f"1..{n}"
                )
        edges = set(system.formation.edges) if system.formation is not None else set()
        for k, s in enumerate(self.topology):
            for i, j in s.edges:
                if (i, j) not in edges and (j, i) not in edges:
                    raise CoopGVFError(
                        f"topology.{k}.edges: {i}-{j} is not an edge of the formation; add it "
                        "to the edges (with its offset) and leave it out of the first "
                        "topology entry"
                    )
        if self.period is not None:
            ratio = self.period / step
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise CoopGVFError(
                    f"the broadcast period 1/rate = {self.period:g} s must be a whole multiple "
                    f"of the step = {step:g} s"
                )

    # -- schedules ------------------------------------------------------------------------
    def active_agents(self, n_agents: int, t: float, tol: float = 1e-9) -> NDArray[np.bool_]:
        """``(N,)``: which agents are active at time ``t``."""
        active = np.ones(n_agents, dtype=bool)
        for d in self.dropouts:
            gone = d.leave <= t + tol and (d.rejoin is None or t + tol < d.rejoin)
            if gone and 1 <= d.agent <= n_agents:
                active[d.agent - 1] = False
        return active

    def active_edges(self, formation: Formation, t: float, tol: float = 1e-9) -> NDArray[np.bool_]:
        """``(E,)``: which edges of ``formation`` the topology schedule has active at ``t``."""
        current = None
        for s in self.topology:
            if s.time <= t + tol:
                current = s
        if current is None:
            return np.ones(formation.n_edges, dtype=bool)
        chosen = {frozenset(e) for e in current.edges}
        return np.array([frozenset(e) in chosen for e in formation.edges], dtype=bool)

    def active_graph(self, formation: Formation, t: float) -> nx.Graph:
        """The graph the consensus runs on at ``t``: active agents, active edges between them.

        Its connected components are the groups that can coordinate; an edge of the
        formation outside this graph is not controlled.

        Examples
        --------
        >>> from coopgvf.coordination import Formation
        >>> comm = Communication(5.0, dropouts=[Dropout(2, 1.0, 2.0)])
        >>> g = comm.active_graph(Formation.chain(4), 1.5)
        >>> sorted(sorted(c) for c in __import__("networkx").connected_components(g))
        [[1], [3, 4]]
        """
        import networkx as nx

        agents = self.active_agents(formation.n_agents, t)
        edges = self.active_edges(formation, t)
        g = nx.Graph()
        g.add_nodes_from(int(i) + 1 for i in np.flatnonzero(agents))
        for (i, j), on in zip(formation.edges, edges, strict=True):
            if on and agents[i - 1] and agents[j - 1]:
                g.add_edge(i, j)
        return g

    def __repr__(self) -> str:
        rate = "continuous" if self.rate is None else f"{self.rate:g} Hz"
        return (
            f"Communication({rate}, delay={self.delay:g}, loss={self.loss:g}, "
            f"estimator={self.estimator!r}, seed={self.seed})"
        )


# ----------------------------------------------------------------------------- the log


@dataclass
class CommunicationLog:
    """Every message of a run, one row each, and the directed links they travelled on.

    ``links[k] = (sender, receiver)`` (agents numbered from 1). Per message (shape
    ``(n_messages,)``, in the order sent): ``link`` (index into ``links``), ``t_sent``,
    ``t_received`` (arrival time, NaN if lost or still in flight at the end),
    ``t_applied`` (the step boundary at which it was processed, NaN if not), ``theta`` and
    ``thetadot`` (the values sent) and ``status`` (code into :data:`STATUS_NAMES`:
    delivered, lost, stale = arrived after a newer one and ignored, discarded = the receiver
    was inactive, in_flight = not arrived by the end). Continuous communication sends no
    messages.
    """

    links: tuple[tuple[int, int], ...]
    link: NDArray[np.int64]
    t_sent: NDArray[np.float64]
    t_received: NDArray[np.float64]
    t_applied: NDArray[np.float64]
    theta: NDArray[np.float64]
    thetadot: NDArray[np.float64]
    status: NDArray[np.int8]
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def n_messages(self) -> int:
        return int(self.link.shape[0])

    @property
    def tail(self) -> NDArray[np.int64]:
        """Sender of each message (agent number)."""
        ends = np.array(self.links, dtype=np.int64).reshape(-1, 2)
        return ends[self.link, 0]

    @property
    def head(self) -> NDArray[np.int64]:
        """Receiver of each message (agent number)."""
        ends = np.array(self.links, dtype=np.int64).reshape(-1, 2)
        return ends[self.link, 1]

    def link_counts(self) -> dict[str, NDArray[np.int64]]:
        """Per link (shape ``(L,)``): ``sent`` and one count per status."""
        n_links = len(self.links)
        out = {"sent": np.bincount(self.link, minlength=n_links).astype(np.int64)}
        for code, name in enumerate(STATUS_NAMES):
            out[name] = np.bincount(
                self.link[self.status == code], minlength=n_links
            ).astype(np.int64)
        return out

    def summary(self) -> dict[str, int]:
        """Totals: messages sent, and per status."""
        out = {"sent": self.n_messages}
        for code, name in enumerate(STATUS_NAMES):
            out[name] = int(np.count_nonzero(self.status == code))
        return out

    def received(self, sender: int, receiver: int) -> dict[str, NDArray[np.float64]]:
        """``t_sent``, ``t_received``, ``theta`` of the messages ``sender -> receiver`` used."""
        try:
            k = self.links.index((sender, receiver))
        except ValueError:
            raise CoopGVFError(f"there is no link {sender} -> {receiver}") from None
        rows = (self.link == k) & (self.status == _DELIVERED)
        return {
            "t_sent": self.t_sent[rows],
            "t_received": self.t_received[rows],
            "theta": self.theta[rows],
        }


def communication_log_to_xarray(log: CommunicationLog) -> xarray.Dataset:
    """The log as an :class:`xarray.Dataset` with a ``message`` and a ``link`` dimension.

    Variables on ``message``: ``tail`` (sender), ``head`` (receiver), ``link_index``, ``t_sent``,
    ``t_received``, ``t_applied``, ``theta``, ``thetadot``, ``status`` (codes with CF
    ``flag_values`` / ``flag_meanings``); on ``link``: ``link_tail``, ``link_head``, ``sent``
    and one count per status. Attributes: the settings and the totals. It can be written
    with ``to_netcdf``.
    """
    import xarray as xr

    ends = np.array(log.links, dtype=np.int64).reshape(-1, 2)
    counts = log.link_counts()
    status_attrs = {
        "flag_values": np.arange(len(STATUS_NAMES), dtype=np.int8),
        "flag_meanings": " ".join(STATUS_NAMES),
    }
    data = {
        "tail": (("message",), log.tail, {"long_name": "sending agent"}),
        "head": (("message",), log.head, {"long_name": "receiving agent"}),
        "link_index": (("message",), log.link.astype(np.int64),
                       {"long_name": "index of the link (position on the link dimension)"}),
        "t_sent": (("message",), log.t_sent, {"units": "s"}),
        "t_received": (("message",), log.t_received,
                       {"units": "s", "long_name": "arrival time (NaN: not received)"}),
        "t_applied": (("message",), log.t_applied,
                      {"units": "s", "long_name": "step boundary at which it was processed"}),
        "theta": (("message",), log.theta, {"long_name": "theta of the sender when sent"}),
        "thetadot": (("message",), log.thetadot, {"units": "1/s"}),
        "status": (("message",), log.status.astype(np.int8), status_attrs),
        "link_tail": (("link",), ends[:, 0], {"long_name": "sending agent"}),
        "link_head": (("link",), ends[:, 1], {"long_name": "receiving agent"}),
    }
    for name, values in counts.items():
        data[name] = (("link",), values, {"long_name": f"messages {name} on the link"})
    attrs = {f"communication_{k}": v for k, v in log.settings.items()}
    attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return xr.Dataset(
        data,
        coords={
            "message": ("message", np.arange(log.n_messages)),
            "link": ("link", [f"{i}->{j}" for i, j in log.links]),
        },
        attrs=attrs,
    )


# ----------------------------------------------------------------------------- the network


class _Network:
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
                self.col_status.append(_LOST)
                continue
            arrival = t + comm.delay + comm.jitter * u_jit
            self.col_arrival.append(arrival)
            self.col_status.append(_IN_FLIGHT)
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
                self.col_status[index] = _DISCARDED
            elif self.has[k] and self.col_sent[index] < self.m_sent[k]:
                self.col_status[index] = _STALE
            else:
                self.col_status[index] = _DELIVERED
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
        arrival[status == _IN_FLIGHT] = np.nan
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


class _Rhs:
    """The right-hand side with the consensus term from the receivers' estimates."""

    def __init__(self, system: CooperativeSystem, net: _Network):
        # the system without its own consensus: rhs gives chi_theta, to which k_c c is added
        self.base = dataclasses.replace(system, formation=None, k_c=0.0)
        self.system, self.net = system, net
        m, n, N = system.kinematics.state_size, system.dim, system.n_agents
        self.x_slice = slice(m, m + N * n)
        self.theta_slice = slice(m + N * n, m + N * (n + 1))
        self.nfev = 0

    def __call__(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        self.nfev += 1
        dy = self.base.rhs(t, y)
        system, net = self.system, self.net
        self.guidance = dy[self.theta_slice].copy()  # chi_theta: the path-following rate
        if net.n_links:
            theta = y[self.theta_slice]
            dy[self.theta_slice] = dy[self.theta_slice] + system.k_c * net.consensus(t, theta)
        off = ~net.agent_on
        if off.any():
            n = system.dim
            dx = dy[self.x_slice].reshape(-1, n)
            dx[off] = 0.0
            dy[self.theta_slice][off] = 0.0
        if not np.all(np.isfinite(dy)):
            raise SimulationError(f"the right-hand side became non-finite at t = {t:.6g} s")
        return dy

    def sent_rate(self, dy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The thetadot messages carry, from the last evaluation ``dy`` at a boundary."""
        if self.net.comm.thetadot == "guidance":
            return self.guidance
        return dy[self.theta_slice]


# ----------------------------------------------------------------------------- the run


def simulate_with_communication(
    system: CooperativeSystem,
    comm: Communication,
    t_end: float,
    *,
    step: float,
    output_interval: float | None = None,
    progress: Callable[[float], None] | None = None,
    name: str = "",
) -> tuple[SimulationResult, CommunicationLog]:
    """Integrate ``system`` with the consensus term fed by ``comm``'s messages (fixed-step RK4).

    Parameters
    ----------
    system : CooperativeSystem
        The problem; its formation gives the links (both directions of every edge).
    comm : Communication
        Rate, delay, loss, estimator, timeout and the dropout and topology schedules.
    t_end : float
        Final time, s.
    step : float
        RK4 step, s; the broadcast period must be a whole multiple of it.
    output_interval : float, optional
        Sampling of the stored results, a whole multiple of the step (default: the step).
    progress : callable, optional
        Called with the simulated time after every step.
    name : str
        Label stored in the result.

    Returns
    -------
    result : SimulationResult
        As :func:`coopgvf.simulation.simulate`; ``attrs`` holds the communication settings
        (``communication_*``) and totals (``messages_sent``, ``messages_lost``,
        ``messages_delivered``, ...).
    log : CommunicationLog
        Every message; see :func:`communication_log_to_xarray`.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle
    >>> sys_ = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
    ...     positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 0.0],
    ...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
    >>> res, log = simulate_with_communication(
    ...     sys_, Communication(5.0, delay=0.1, loss=0.2, seed=0), 2.0, step=0.01)
    >>> res.success, log.summary()["sent"], res.attrs["messages_sent"]
    (True, 20, 20)
    """
    t_end = float(t_end)
    if not np.isfinite(t_end) or t_end <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    if step is None:
        raise SimulationError("communication needs a fixed RK4 step, e.g. step = 0.01")
    step = float(step)
    if not np.isfinite(step) or step <= 0:
        raise SimulationError(f"step must be a finite number > 0, got {step!r}")
    if step > t_end:
        raise SimulationError(f"step = {step:g} s is larger than the run (t_end = {t_end:g} s)")
    if not isinstance(comm, Communication):
        raise SimulationError(f"comm must be a Communication, got {type(comm).__name__}")
    plain = system.kinematics.state_size + system.n_agents * (system.dim + 1)
    if system.state_size != plain:
        raise SimulationError(
            f"communication runs agents whose state is (X, theta) only; a "
            f"{type(system).__name__} has {system.state_size - plain} more states (vehicles)"
        )
    if output_interval is None:
        output_interval = step
    output_interval = float(output_interval)
    ratio = output_interval / step
    every = round(ratio)
    if not np.isfinite(ratio) or every < 1 or abs(ratio - every) > 1e-6 * ratio:
        raise SimulationError(
            f"output_interval = {output_interval:g} s must be a whole multiple of the "
            f"step = {step:g} s"
        )
    from coopgvf.simulation import MAX_OUTPUT_SAMPLES

    n_out = int(np.floor(t_end / output_interval)) + 2
    if n_out * system.state_size > MAX_OUTPUT_SAMPLES:
        raise SimulationError(
            f"output_interval = {output_interval:g} s would store {n_out} samples of "
            f"{system.state_size} numbers; choose a larger output interval"
        )
    comm.check(system, step)

    start = _time.perf_counter()
    net = _Network(system, comm, step)
    rhs = _Rhs(system, net)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        ts, ys, status, message = _run(system, net, rhs, t_end, step, every, progress)
    wall = _time.perf_counter() - start
    log = net.log()
    result = build_result(
        system,
        np.asarray(ts),
        np.asarray(ys).reshape(len(ts), system.state_size),
        status=status,
        message=message,
        nfev=rhs.nfev,
        wall_time=wall,
        method="rk4",
        name=name,
    )
    result.attrs.update({f"communication_{k}": v for k, v in log.settings.items()})
    result.attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return result, log


def _run(system, net: _Network, rhs: _Rhs, t_end, step, every, progress):
    from coopgvf.simulation import rk4_step

    y = system.initial_state()
    ts, ys = [0.0], [y.copy()]
    n_steps = int(np.floor(t_end / step + 1e-9))
    rest = t_end - n_steps * step
    status, message = "success", "the run reached t_end"
    m, n, N = system.kinematics.state_size, system.dim, system.n_agents
    th = slice(m + N * n, m + N * (n + 1))
    t, h = 0.0, step
    try:
        for s in range(1, n_steps + (1 if rest > 1e-9 * step else 0) + 1):
            if s > n_steps:
                h = rest
            # 1. schedules
            agents, edges = net.schedule(t)
            if not (np.array_equal(agents, net.agent_on) and np.array_equal(edges, net.edge_on)):
                leaving = net.agent_on & ~agents
                if net.comm.continuous and leaving.any():
                    k_old = rhs(t, y)  # the leaving agents' last values, as last heard
                    net.hold_live(t, y[th], rhs.sent_rate(k_old), leaving)
                net.set_activity(agents, edges)
            elif s == 1:
                net.set_activity(agents, edges)
            # 2. messages arrived by t, then 3. broadcasts of this boundary
            net.deliver(t)
            net.update_mask(t)
            k1 = rhs(t, y)
            net.broadcast(s - 1, t, y[th], rhs.sent_rate(k1))
            if net.deliver(t):  # zero-delay messages are used at once
                net.update_mask(t)
                k1 = rhs(t, y)
            # 4. one RK4 step with the estimates evaluated at the stage times
            y = rk4_step(rhs, t, y, h, k1)
            t = s * step if s <= n_steps else t_end
            if not np.all(np.isfinite(y)):
                status = "failed"
                message = f"the state became non-finite at t = {t:.6g} s"
                break
            if s % every == 0 or s > n_steps or s == n_steps:
                ts.append(t)
                ys.append(y)
            if progress is not None:
                progress(t)
    except CoopGVFError as err:
        status, message = "failed", str(err)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    return ts, ys, status, message


# ----------------------------------------------------------------------------- scenarios


def run_scenario(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> tuple[SimulationResult, CommunicationLog]:
    """Run a scenario that has a ``[communication]`` section; return the result and the log.

    :meth:`coopgvf.scenario.Scenario.run` calls this and returns the result only.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d", ["t_end=1", "solver.method=rk4", "solver.step=0.01",
    ...                                 "communication.rate=5", "communication.loss=0.2"])
    >>> res, log = run_scenario(sc)
    >>> res.success, log.n_messages
    (True, 10)
    """
    if scenario.communication is None:
        raise CoopGVFError(f"scenario {scenario.name!r} has no [communication] section")
    s = scenario.solver
    return simulate_with_communication(
        scenario.build_system(),
        scenario.communication.build(),
        scenario.t_end,
        step=s.step,  # type: ignore[arg-type]
        output_interval=s.output_interval,
        progress=progress,
        name=scenario.name,
    )
