"""The communication settings: rate, delay, jitter, loss, estimator, timeout, schedules."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.communication.events import Dropout, TopologySwitch
from coopgvf.errors import CoopGVFError

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx

    from coopgvf.engine.system import CooperativeSystem
    from coopgvf.model.formation import Formation

__all__ = ["ESTIMATORS", "THETADOTS", "Communication"]

#: How a receiver turns the last message into an estimate of the sender's theta.
ESTIMATORS = ("extrapolate", "hold")
#: Which rate a message carries: the sender's path-following rate ``chi_theta`` (its
#: thetadot without its own consensus correction) or its whole ``thetadot``.
THETADOTS = ("guidance", "total")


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
            if not ratio < 2.0**53:  # beyond the steps a run counts exactly (int64, float)
                raise CoopGVFError(
                    f"the broadcast period 1/rate = {self.period:g} s is {ratio:.3g} steps of "
                    f"{step:g} s, more than a run can count (2**53); use a higher rate"
                )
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
        >>> from coopgvf.model.formation import Formation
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
