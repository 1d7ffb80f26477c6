"""Coordination of the virtual coordinates ``theta_i`` over a communication graph.

docs/theory.md section 5: ``c_i = -sum_{j in N_i} a_ij (theta_i - theta_j - Delta_ij)`` with
``Delta_ji = -Delta_ij``; in matrix form ``c = -D W (D^T theta - Delta)`` where ``D`` is the
incidence matrix (one column per edge ``(i, j)``, ``+1`` at ``i`` and ``-1`` at ``j``), ``W`` the
edge weights, and ``L = D W D^T`` the Laplacian. The coordination error of edge ``(i, j)`` is
``e_ij = theta_i - theta_j - Delta_ij``. Agents are numbered from 1 (as in files and plots).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    import networkx as nx

from coopgvf.errors import GraphError

__all__ = ["Formation"]

Edge = tuple[int, int]


def _as_int(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise GraphError(f"{what} must be an agent number (integer), got {value!r}")
    return int(value)


class Formation:
    """A connected undirected communication graph with desired offsets ``Delta_ij``.

    Parameters
    ----------
    n_agents : int
        Number of agents, numbered ``1..n_agents``.
    edges : iterable of (i, j)
        Undirected links; the order ``(i, j)`` fixes the orientation of the offset.
    offsets : sequence of float or mapping (i, j) -> float, optional
        ``Delta_ij`` per edge (default 0: agents together). A mapping may give an edge in
        either orientation; ``Delta_ji = -Delta_ij`` is applied.
    weights : sequence of float, optional
        Positive edge weights ``a_ij`` (default 1).
    tol : float
        Tolerance on the sum of offsets around a cycle.

    Raises
    ------
    GraphError
        For no agents, self-loops, edges naming unknown agents, an edge listed twice, a
        disconnected graph (naming its components), or offsets that do not add up to zero
        around a cycle (naming the cycle and the sum).

    Examples
    --------
    The paper's 3-D chain 1-2-3-4 with ``Delta = pi/6`` on each edge:

    >>> fm = Formation.chain(4, np.pi / 6)
    >>> fm.edge_labels
    ('1-2', '2-3', '3-4')
    >>> np.round(fm.edge_errors(np.array([np.pi / 2, np.pi / 3, np.pi / 6, 0.0])), 12)
    array([0., 0., 0.])
    """

    def __init__(
        self,
        n_agents: int,
        edges: Iterable[Sequence[int]],
        offsets: Sequence[float] | Mapping[Edge, float] | None = None,
        weights: Sequence[float] | None = None,
        *,
        tol: float = 1e-9,
    ):
        n = _as_int(n_agents, "n_agents")
        if n < 1:
            raise GraphError(f"a formation needs at least 1 agent, got n_agents = {n}")
        self.n_agents = n
        edge_list: list[Edge] = []
        seen: dict[frozenset, Edge] = {}
        for e in edges:
            if len(e) != 2:
                raise GraphError(f"an edge must name two agents, got {e!r}")
            i, j = _as_int(e[0], "edge end"), _as_int(e[1], "edge end")
            for a in (i, j):
                if not 1 <= a <= n:
                    raise GraphError(
                        f"edge {i}-{j} names unknown agent {a}; agents are numbered 1..{n}"
                    )
            if i == j:
                raise GraphError(f"edge {i}-{j} is a self-loop; an agent cannot be its own "
                                 "neighbour")
            key = frozenset((i, j))
            if key in seen:
                raise GraphError(f"edge {i}-{j} is listed twice (already as "
                                 f"{seen[key][0]}-{seen[key][1]})")
            seen[key] = (i, j)
            edge_list.append((i, j))
        self.edges: tuple[Edge, ...] = tuple(edge_list)
        self._edge_set = frozenset(edge_list)
        m = len(edge_list)
        self.offsets = self._offsets(offsets, m)
        if weights is None:
            self.weights = np.ones(m)
        else:
            w = np.asarray(weights, dtype=float)
            if w.shape != (m,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise GraphError(f"weights must be {m} finite numbers > 0, got {weights!r}")
            self.weights = w
        # the checks walk a spanning forest of the graph (plain Python: importing networkx
        # and scipy.sparse would cost more than checking a 10,000-agent ring)
        self._delta = {e: float(d) for e, d in zip(self.edges, self.offsets, strict=True)}
        self._adjacent: list[list[int]] = [[] for _ in range(n + 1)]
        for i, j in edge_list:
            self._adjacent[i].append(j)
            self._adjacent[j].append(i)
        parent, potential = self._spanning_forest()
        self._check_connected(parent)
        self._check_cycles(tol, parent, potential)
        self._tails = np.array([e[0] - 1 for e in edge_list], dtype=np.intp)
        self._heads = np.array([e[1] - 1 for e in edge_list], dtype=np.intp)

    # -- construction helpers -------------------------------------------------------------
    def _offsets(self, offsets, m: int) -> NDArray[np.float64]:
        if offsets is None:
            return np.zeros(m)
        if isinstance(offsets, Mapping):
            out = np.zeros(m)
            index = {e: k for k, e in enumerate(self.edges)}
            for key, value in offsets.items():
                i, j = (_as_int(key[0], "offset edge end"), _as_int(key[1], "offset edge end"))
                if (i, j) in index:
                    out[index[(i, j)]] = float(value)
                elif (j, i) in index:
                    out[index[(j, i)]] = -float(value)
                else:
                    raise GraphError(f"offset given for {i}-{j}, which is not an edge")
        else:
            out = np.asarray(offsets, dtype=float)
            if out.shape != (m,):
                raise GraphError(f"offsets must be {m} numbers (one per edge), got {offsets!r}")
        if not np.all(np.isfinite(out)):
            raise GraphError(f"offsets must be finite, got {out.tolist()}")
        return out

    def _spanning_forest(self) -> tuple[list[int], list[float]]:
        """Breadth-first spanning forest of agents ``1..N``.

        Returns ``parent`` (0 at each tree's root) and the potential ``phi``: the values of
        theta that satisfy every tree edge, ``phi_i - phi_j = Delta_ij``, with ``phi = 0``
        at the roots.
        """
        n = self.n_agents
        parent = [-1] * (n + 1)
        potential = [0.0] * (n + 1)
        for root in range(1, n + 1):
            if parent[root] != -1:
                continue
            parent[root] = 0
            queue = [root]
            for v in queue:  # the list grows while it is walked: breadth-first order
                for u in self._adjacent[v]:
                    if parent[u] == -1:
                        parent[u] = v
                        # theta_v - theta_u = Delta_vu at the formation: phi_u = phi_v - Delta_vu
                        potential[u] = potential[v] - self.oriented_offset(v, u)
                        queue.append(u)
        return parent, potential

    def _root(self, parent: list[int], v: int) -> int:
        while parent[v] != 0:
            v = parent[v]
        return v

    def _check_connected(self, parent: list[int]) -> None:
        roots = [v for v in range(1, self.n_agents + 1) if parent[v] == 0]
        if len(roots) > 1:
            members: dict[int, list[int]] = {r: [] for r in roots}
            for v in range(1, self.n_agents + 1):
                members[self._root(parent, v)].append(v)
            comps = sorted(members.values(), key=lambda c: c[0])
            text = "; ".join("{" + ", ".join(map(str, c)) + "}" for c in comps)
            raise GraphError(
                f"the communication graph is disconnected: {len(comps)} components {text}; "
                "the paper's Assumption 2 needs an undirected connected graph"
            )

    def oriented_offset(self, i: int, j: int) -> float:
        """``Delta_ij`` for the edge between ``i`` and ``j`` in the orientation ``i -> j``."""
        if (i, j) in self._delta:
            return self._delta[(i, j)]
        if (j, i) in self._delta:
            return -self._delta[(j, i)]
        raise GraphError(f"{i}-{j} is not an edge of the formation")

    def _tree_path(self, parent: list[int], i: int, j: int) -> list[int]:
        """Agents on the spanning-tree path from ``i`` to ``j``."""
        up_i, up_j = [i], [j]
        seen = {i: 0}
        while parent[up_i[-1]] != 0:
            up_i.append(parent[up_i[-1]])
            seen[up_i[-1]] = len(up_i) - 1
        while up_j[-1] not in seen:
            up_j.append(parent[up_j[-1]])
        return up_i[: seen[up_j[-1]] + 1] + up_j[-2::-1]

    def _check_cycles(self, tol: float, parent: list[int], potential: list[float]) -> None:
        """Offsets must add up to zero around every cycle: with the tree potentials, every
        edge must satisfy ``Delta_ij = phi_i - phi_j``; an edge that does not closes a cycle
        (its fundamental cycle) whose offsets add up to the residual."""
        scale = 1.0 + float(np.sum(np.abs(self.offsets)))
        for (i, j), d in self._delta.items():
            if parent[j] == i or parent[i] == j:
                continue  # tree edge: holds by construction
            total = d - (potential[i] - potential[j])
            if abs(total) > tol * scale:
                ring = [*self._tree_path(parent, j, i), j]  # j -> ... -> i, then the edge i -> j
                total = sum(self.oriented_offset(a, b) for a, b in zip(ring, ring[1:],
                                                                         strict=False))
                path = "-".join(map(str, ring))
                raise GraphError(
                    f"offsets around the cycle {path} add up to {total:.6g}, not 0, so no "
                    "formation can satisfy them; on a closed path of period T, subtract T from "
                    f"one edge of the cycle (e.g. 2*pi/N - 2*pi on the closing edge of a ring)"
                )

    @cached_property
    def graph(self) -> nx.Graph:
        """The graph as a networkx ``Graph`` (edges carry ``delta`` and ``weight``)."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(1, self.n_agents + 1))
        for (i, j), d, w in zip(self.edges, self.offsets, self.weights, strict=True):
            g.add_edge(i, j, delta=float(d), weight=float(w))
        return g

    @cached_property
    def _incidence(self):
        import scipy.sparse as sp

        m = self.n_edges
        cols = np.arange(m)
        return sp.csr_matrix(
            (np.concatenate([np.ones(m), -np.ones(m)]),
             (np.concatenate([self._tails, self._heads]), np.concatenate([cols, cols]))),
            shape=(self.n_agents, m),
        )

    @cached_property
    def _dw(self):
        import scipy.sparse as sp

        return (self._incidence @ sp.diags(self.weights)).tocsr()

    @classmethod
    def chain(cls, n_agents: int, delta: float = 0.0) -> Formation:
        """Path graph ``1-2-...-N`` with the same offset on every edge."""
        edges = [(i, i + 1) for i in range(1, n_agents)]
        return cls(n_agents, edges, [delta] * len(edges))

    @classmethod
    def ring(cls, n_agents: int, period: float = 2 * np.pi) -> Formation:
        """Ring ``1-2-...-N-1`` spreading agents evenly over a closed path of ``period``.

        ``Delta = period / N`` on the ``N - 1`` edges ``i -> i+1`` and
        ``period / N - period`` on the closing edge ``N -> 1``, so the offsets add up to zero
        around the cycle (docs/theory.md section 5). With fewer than 3 agents this is a chain.

        Examples
        --------
        >>> Formation.ring(3).offsets.round(6)
        array([ 2.094395,  2.094395, -4.18879 ])
        """
        n = _as_int(n_agents, "n_agents")
        if n < 1:
            raise GraphError(f"a ring needs at least 1 agent, got n_agents = {n}")
        if n < 3:
            return cls.chain(n, period / n)
        edges = [(i, i + 1) for i in range(1, n)] + [(n, 1)]
        d = period / n
        return cls(n, edges, [d] * (n - 1) + [d - period])

    @classmethod
    def from_graph(cls, graph: nx.Graph, delta: str = "delta") -> Formation:
        """From a networkx graph on nodes ``1..N`` whose edges carry the offset attribute.

        The edge orientation is the order networkx reports it in.
        """
        nodes = sorted(graph.nodes)
        if nodes != list(range(1, len(nodes) + 1)):
            raise GraphError(f"graph nodes must be the agents 1..N, got {nodes[:10]}")
        edges = list(graph.edges)
        offsets = [float(graph.edges[e].get(delta, 0.0)) for e in edges]
        weights = [float(graph.edges[e].get("weight", 1.0)) for e in edges]
        return cls(len(nodes), edges, offsets, weights)

    # -- matrices -------------------------------------------------------------------------
    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def edge_labels(self) -> tuple[str, ...]:
        """Labels ``"i-j"`` in edge order."""
        return tuple(f"{i}-{j}" for i, j in self.edges)

    def incidence(self, sparse: bool = False):
        """Incidence matrix ``D`` (N, E): ``+1`` at an edge's tail, ``-1`` at its head."""
        return self._incidence.copy() if sparse else self._incidence.toarray()

    def laplacian(self, sparse: bool = False):
        """Weighted Laplacian ``L = D W D^T``, shape ``(N, N)``."""
        lap = (self._dw @ self._incidence.T).tocsr()
        return lap if sparse else lap.toarray()

    # -- the consensus term ---------------------------------------------------------------
    def edge_errors(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``e_ij = theta_i - theta_j - Delta_ij`` per edge, shape ``(..., E)``."""
        theta = np.asarray(theta, dtype=float)
        return theta[..., self._tails] - theta[..., self._heads] - self.offsets

    def consensus(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``c = -D W (D^T theta - Delta)``, shape ``(..., N)``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1] != self.n_agents:
            raise GraphError(f"theta must have {self.n_agents} entries (one per agent), got "
                             f"shape {theta.shape}")
        if self.n_edges == 0:
            return np.zeros(theta.shape)
        e = self.edge_errors(theta)
        flat = e.reshape(-1, self.n_edges)
        c = -(self._dw @ flat.T).T
        return c.reshape(theta.shape)

    def __repr__(self) -> str:
        return f"Formation(n_agents={self.n_agents}, edges={list(self.edge_labels)})"
