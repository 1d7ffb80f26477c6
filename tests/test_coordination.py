"""Tests of the coordination of the virtual coordinates (docs/theory.md section 5)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from coopgvf.errors import CoopGVFError, GraphError
from coopgvf.model.formation import Formation

SETTINGS = settings(max_examples=60, deadline=None, database=None)
value = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def graphs(draw, max_agents=8, weighted=True):
    """A random connected graph: a random tree plus extra edges, random orientations/order.

    Returns (n, edges, weights, theta_star) with consistent offsets Delta = D^T theta_star.
    """
    n = draw(st.integers(2, max_agents))
    edges = [(draw(st.integers(1, i - 1)), i) for i in range(2, n + 1)]
    tree = {frozenset(e) for e in edges}
    others = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)
              if frozenset((i, j)) not in tree]
    if others:
        edges += draw(st.lists(st.sampled_from(others), unique=True, max_size=len(others)))
    edges = [(j, i) if draw(st.booleans()) else (i, j) for i, j in edges]
    edges = draw(st.permutations(edges))
    m = len(edges)
    weights = (
        np.array(draw(st.lists(st.floats(0.2, 3.0), min_size=m, max_size=m)))
        if weighted else None
    )
    theta_star = np.array(draw(st.lists(value, min_size=n, max_size=n)))
    return n, list(edges), weights, theta_star


def incidence(n, edges):
    d = np.zeros((n, len(edges)))
    for k, (i, j) in enumerate(edges):
        d[i - 1, k] = 1.0
        d[j - 1, k] = -1.0
    return d


def offsets_from(theta_star, edges):
    return np.array([theta_star[i - 1] - theta_star[j - 1] for i, j in edges])


def make(graph, **kw):
    n, edges, weights, theta_star = graph
    return Formation(n, edges, offsets_from(theta_star, edges), weights, **kw)


# --- matrices ------------------------------------------------------------------------------


@given(graph=graphs())
@SETTINGS
def test_laplacian_is_incidence_times_transpose(graph):
    n, edges, weights, _ = graph
    fm = make(graph)
    d = incidence(n, edges)
    np.testing.assert_array_equal(fm.incidence(), d)
    np.testing.assert_array_equal(fm.incidence(sparse=True).toarray(), d)
    lap = fm.laplacian()
    np.testing.assert_allclose(lap, d @ np.diag(weights) @ d.T, atol=1e-12)
    np.testing.assert_allclose(fm.laplacian(sparse=True).toarray(), lap, atol=0)
    # the usual graph Laplacian (degree minus adjacency)
    g = nx.Graph()
    g.add_nodes_from(range(1, n + 1))
    for (i, j), w in zip(edges, weights, strict=True):
        g.add_edge(i, j, weight=w)
    ref = nx.laplacian_matrix(g, nodelist=range(1, n + 1), weight="weight").toarray()
    np.testing.assert_allclose(lap, ref, atol=1e-12)
    # symmetric, zero row sums, one zero eigenvalue (connected)
    np.testing.assert_allclose(lap, lap.T, atol=0)
    np.testing.assert_allclose(lap.sum(axis=1), 0.0, atol=1e-12)
    eig = np.linalg.eigvalsh(lap)
    assert abs(eig[0]) < 1e-9 and eig[1] > 1e-9


@given(graph=graphs(weighted=False))
@SETTINGS
def test_unweighted_laplacian(graph):
    n, edges, _, _ = graph
    fm = make(graph)
    d = incidence(n, edges)
    np.testing.assert_array_equal(fm.laplacian(), d @ d.T)
    np.testing.assert_array_equal(fm.weights, np.ones(len(edges)))


@given(graph=graphs())
@SETTINGS
def test_incidence_columns(graph):
    _, edges, _, _ = graph
    d = make(graph).incidence()
    assert d.shape == (graph[0], len(edges))
    np.testing.assert_array_equal(d.sum(axis=0), 0.0)
    for k, (i, j) in enumerate(edges):
        assert d[i - 1, k] == 1.0 and d[j - 1, k] == -1.0
        assert np.count_nonzero(d[:, k]) == 2


# --- the consensus term ----------------------------------------------------------------------


@given(graph=graphs(), data=st.data())
@SETTINGS
def test_consensus_matrix_and_per_agent_forms(graph, data):
    n, edges, weights, theta_star = graph
    fm = make(graph)
    theta = np.array(data.draw(st.lists(value, min_size=n, max_size=n)))
    delta = offsets_from(theta_star, edges)
    d = incidence(n, edges)
    c = fm.consensus(theta)
    assert c.shape == (n,)
    np.testing.assert_allclose(c, -d @ np.diag(weights) @ (d.T @ theta - delta), atol=1e-10)
    # per agent: c_i = -sum_j a_ij (theta_i - theta_j - Delta_ij), Delta_ji = -Delta_ij
    nbrs: dict[int, list[tuple[int, float, float]]] = {i: [] for i in range(1, n + 1)}
    for (i, j), dl, w in zip(edges, delta, weights, strict=True):
        nbrs[i].append((j, dl, w))
        nbrs[j].append((i, -dl, w))
    for i in range(1, n + 1):
        want = -sum(w * (theta[i - 1] - theta[j - 1] - dl) for j, dl, w in nbrs[i])
        assert c[i - 1] == pytest.approx(want, abs=1e-10)
    # edge errors
    np.testing.assert_allclose(fm.edge_errors(theta), d.T @ theta - delta, atol=1e-12)
    # the consensus term sums to zero (mean of theta invariant) and vanishes at theta_star + a
    assert np.sum(c) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(fm.consensus(theta_star + 3.7), 0.0, atol=1e-9)
    np.testing.assert_allclose(fm.edge_errors(theta_star - 1.0), 0.0, atol=1e-12)


@given(graph=graphs(max_agents=6))
@SETTINGS
def test_consensus_vectorised(graph):
    n = graph[0]
    fm = make(graph)
    rng = np.random.default_rng(n)
    theta = rng.uniform(-5, 5, size=(3, 2, n))
    c = fm.consensus(theta)
    e = fm.edge_errors(theta)
    assert c.shape == (3, 2, n) and e.shape == (3, 2, fm.n_edges)
    for i in range(3):
        for j in range(2):
            np.testing.assert_allclose(c[i, j], fm.consensus(theta[i, j]), atol=1e-12)
            np.testing.assert_allclose(e[i, j], fm.edge_errors(theta[i, j]), atol=1e-12)


@given(graph=graphs(max_agents=7), data=st.data())
@settings(max_examples=25, deadline=None, database=None)
@pytest.mark.slow
def test_consensus_alone_converges(graph, data):
    """thetadot = consensus(theta) drives every edge error to zero from a random start."""
    n = graph[0]
    fm = make(graph)
    theta0 = np.array(data.draw(st.lists(value, min_size=n, max_size=n)))
    lap = fm.laplacian()
    lam2 = np.linalg.eigvalsh(lap)[1]
    t_end = 30.0 / lam2
    sol = solve_ivp(lambda t, th: fm.consensus(th), (0.0, t_end), theta0, method="BDF",
                    jac=-lap, rtol=1e-10, atol=1e-12)
    assert sol.success
    final = sol.y[:, -1]
    np.testing.assert_allclose(fm.edge_errors(final), 0.0, atol=1e-6)
    # mean preserved: the limit is theta_star shifted to the initial mean
    theta_star = graph[3]
    np.testing.assert_allclose(final, theta_star - theta_star.mean() + theta0.mean(), atol=1e-6)


def test_complete_graph_converges_to_average_plus_offsets():
    n = 5
    edges = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
    theta_star = np.linspace(0.0, 2.0, n)
    fm = Formation(n, edges, offsets_from(theta_star, edges))
    theta0 = np.array([3.0, -1.0, 0.5, 2.0, 7.0])
    sol = solve_ivp(lambda t, th: fm.consensus(th), (0, 20), theta0, rtol=1e-10, atol=1e-12)
    want = theta0.mean() + theta_star - theta_star.mean()
    np.testing.assert_allclose(sol.y[:, -1], want, atol=1e-8)


# --- ring and chain ----------------------------------------------------------------------------


@pytest.mark.parametrize("n", [3, 4, 5, 8])
@pytest.mark.parametrize("period", [2 * np.pi, 4 * np.pi, 7.5])
def test_ring_offsets_add_up_to_zero(n, period):
    fm = Formation.ring(n, period)
    assert fm.edges == tuple((i, i + 1) for i in range(1, n)) + ((n, 1),)
    np.testing.assert_allclose(fm.offsets[:-1], period / n)
    assert fm.offsets[-1] == pytest.approx(period / n - period)
    assert np.sum(fm.offsets) == pytest.approx(0.0, abs=1e-12)
    # agents spread evenly: theta_i = theta_1 - (i - 1) T / N satisfies every edge
    theta = 0.3 - np.arange(n) * period / n
    np.testing.assert_allclose(fm.edge_errors(theta), 0.0, atol=1e-12)
    np.testing.assert_allclose(fm.consensus(theta), 0.0, atol=1e-12)


def test_ring_of_two_is_a_chain():
    fm = Formation.ring(2, 2 * np.pi)
    assert fm.edges == ((1, 2),)
    assert fm.offsets[0] == pytest.approx(np.pi)


@pytest.mark.parametrize("n", [0, -3])
def test_ring_refuses_no_agents(n):
    """Regression: ring(0) once built a 1-agent formation (n replaced by max(n, 1))."""
    with pytest.raises(GraphError, match="at least 1 agent"):
        Formation.ring(n)


def test_single_agent_consensus_is_zero():
    """Regression: with no edges, consensus once failed in numpy's reshape(-1, 0)."""
    fm = Formation(1, [])
    np.testing.assert_array_equal(fm.consensus(np.array([0.3])), [0.0])
    np.testing.assert_array_equal(fm.consensus(np.ones((4, 1))), np.zeros((4, 1)))
    np.testing.assert_array_equal(Formation.ring(1).consensus(np.array([2.0])), [0.0])


def test_single_agent_formation_matrices():
    fm = Formation(1, [])
    assert fm.n_edges == 0
    assert fm.laplacian().shape == (1, 1)
    assert fm.edge_errors(np.array([0.3])).shape == (0,)


def test_chain_paper_3d():
    fm = Formation.chain(4, np.pi / 6)
    assert fm.edge_labels == ("1-2", "2-3", "3-4")
    theta = np.array([np.pi / 2, np.pi / 3, np.pi / 6, 0.0])
    np.testing.assert_allclose(fm.edge_errors(theta), 0.0, atol=1e-15)
    np.testing.assert_allclose(fm.edge_errors(np.zeros(4)), -np.pi / 6)


# --- construction from networkx and mappings ---------------------------------------------------


def test_from_graph():
    g = nx.Graph()
    g.add_edge(1, 2, delta=0.5, weight=2.0)
    g.add_edge(2, 3, delta=0.25)
    g.add_edge(3, 4)
    g.add_edge(1, 4, delta=0.75)  # consistent: 0.5 + 0.25 + 0 - 0.75 = 0 around 1-2-3-4-1
    fm = Formation.from_graph(g)
    assert fm.n_agents == 4
    for u, v in g.edges:
        want = g.edges[u, v].get("delta", 0.0)
        assert fm.oriented_offset(u, v) == pytest.approx(want)
        assert fm.oriented_offset(v, u) == pytest.approx(-want)
    ref = nx.laplacian_matrix(g, nodelist=[1, 2, 3, 4], weight="weight").toarray()
    np.testing.assert_allclose(fm.laplacian(), ref)


def test_from_graph_directed_keeps_the_orientation():
    """An undirected nx.Graph reports (4, 1) as (1, 4); a DiGraph keeps the given orientation."""
    g = nx.DiGraph()
    g.add_edge(1, 2, delta=0.5)
    g.add_edge(2, 3, delta=0.25)
    g.add_edge(3, 4, delta=0.0)
    g.add_edge(4, 1, delta=-0.75)
    fm = Formation.from_graph(g)
    assert fm.edges == ((1, 2), (2, 3), (3, 4), (4, 1))
    np.testing.assert_allclose(fm.offsets, [0.5, 0.25, 0.0, -0.75])


def test_from_graph_custom_attribute_and_bad_nodes():
    g = nx.path_graph([1, 2, 3])
    nx.set_edge_attributes(g, 0.1, "spacing")
    fm = Formation.from_graph(g, delta="spacing")
    np.testing.assert_allclose(fm.offsets, [0.1, 0.1])
    with pytest.raises(GraphError, match=r"graph nodes must be the agents 1..N, got \[0, 1, 2\]"):
        Formation.from_graph(nx.path_graph(3))


def test_offsets_mapping_reversed_orientation_is_negated():
    fm = Formation(3, [(1, 2), (2, 3)], {(2, 1): 0.5, (2, 3): 0.25})
    np.testing.assert_allclose(fm.offsets, [-0.5, 0.25])
    assert fm.oriented_offset(2, 1) == pytest.approx(0.5)
    assert fm.oriented_offset(1, 2) == pytest.approx(-0.5)
    # missing entries default to 0
    np.testing.assert_allclose(Formation(3, [(1, 2), (2, 3)], {(3, 2): 1.0}).offsets, [0.0, -1.0])
    # the same formation given by a sequence
    seq = Formation(3, [(1, 2), (2, 3)], [-0.5, 0.25])
    theta = np.array([0.1, 0.9, -0.4])
    np.testing.assert_allclose(fm.consensus(theta), seq.consensus(theta))


# --- errors ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "kwargs", "pattern"),
    [
        ((3, [(1, 2)]), {}, r"disconnected: 2 components \{1, 2\}; \{3\}"),
        ((5, [(1, 2), (3, 4)]), {}, r"3 components \{1, 2\}; \{3, 4\}; \{5\}"),
        ((2, [(1, 1), (1, 2)]), {}, r"edge 1-1 is a self-loop"),
        ((3, [(1, 2), (2, 4)]), {}, r"edge 2-4 names unknown agent 4; agents are numbered 1..3"),
        ((3, [(0, 1), (1, 2)]), {}, r"names unknown agent 0"),
        ((3, [(1, 2), (2, 3), (2, 1)]), {}, r"edge 2-1 is listed twice \(already as 1-2\)"),
        ((0, []), {}, r"at least 1 agent, got n_agents = 0"),
        ((2.5, [(1, 2)]), {}, r"n_agents must be an agent number"),
        ((3, [(1, 2), (2, 3)], [0.1]), {}, r"offsets must be 2 numbers \(one per edge\)"),
        ((3, [(1, 2), (2, 3)], [0.1, np.nan]), {}, r"offsets must be finite"),
        ((3, [(1, 2), (2, 3)], {(1, 3): 0.1}), {}, r"offset given for 1-3, which is not an edge"),
        ((3, [(1, 2), (2, 3)], None, [1.0, -1.0]), {}, r"weights must be 2 finite numbers > 0"),
        ((3, [(1, 2), (2, 3)], None, [1.0]), {}, r"weights must be 2 finite numbers > 0"),
        ((3, [(1, 2, 3)]), {}, r"an edge must name two agents"),
        ((3, [(1, "2")]), {}, r"edge end must be an agent number"),
    ],
)
def test_graph_errors(args, kwargs, pattern):
    with pytest.raises(GraphError, match=pattern):
        Formation(*args, **kwargs)


def test_inconsistent_offsets_around_a_cycle():
    with pytest.raises(GraphError) as info:
        Formation(3, [(1, 2), (2, 3), (3, 1)], [1.0, 1.0, 1.0])
    msg = str(info.value)
    # names the cycle (some rotation/orientation of 1-2-3) and the sum (+-3)
    cycle = msg.split("cycle ")[1].split(" ")[0]
    nodes = [int(v) for v in cycle.split("-")]
    assert nodes[0] == nodes[-1] and sorted(nodes[:-1]) == [1, 2, 3]
    assert "add up to 3," in msg or "add up to -3," in msg
    assert "period" in msg and "2*pi/N - 2*pi" in msg


def test_naive_ring_offsets_are_refused_with_the_hint():
    n = 4
    edges = [(1, 2), (2, 3), (3, 4), (4, 1)]
    with pytest.raises(GraphError, match=r"add up to -?6\.28319, not 0.*subtract T"):
        Formation(n, edges, [2 * np.pi / n] * n)
    # the corrected ring is accepted
    Formation(n, edges, [2 * np.pi / n] * 3 + [2 * np.pi / n - 2 * np.pi])


def test_cycle_tolerance():
    edges = [(1, 2), (2, 3), (3, 1)]
    Formation(3, edges, [1.0, 1.0, -2.0 + 1e-12])
    with pytest.raises(GraphError):
        Formation(3, edges, [1.0, 1.0, -2.0 + 1e-6])
    Formation(3, edges, [1.0, 1.0, -2.0 + 1e-6], tol=1e-5)


def test_consensus_wrong_length():
    with pytest.raises(GraphError, match=r"theta must have 3 entries \(one per agent\)"):
        Formation.chain(3).consensus(np.zeros(4))


def test_graph_error_is_coopgvf_error():
    assert issubclass(GraphError, CoopGVFError)


@SETTINGS
@given(graphs(max_agents=10), st.data())
def test_inconsistent_random_graphs_name_a_real_cycle_and_its_sum(g, data):
    """Perturbing one offset that lies on a cycle: refused, naming a cycle of the graph that
    goes through that edge, with the sum of its offsets equal to the perturbation."""
    n, edges, weights, theta_star = g
    offsets = [theta_star[i - 1] - theta_star[j - 1] for i, j in edges]
    Formation(n, edges, offsets, weights)  # consistent: accepted
    graph = nx.Graph(edges)
    on_cycle = [k for k, e in enumerate(edges)
                if nx.has_path(nx.restricted_view(graph, [], [e]), *e)]
    if not on_cycle:
        return  # a tree: every offset is consistent
    k = data.draw(st.sampled_from(on_cycle))
    bump = data.draw(st.sampled_from([-2.5, 0.75, 3.0]))
    offsets[k] += bump
    with pytest.raises(GraphError) as info:
        Formation(n, edges, offsets, weights)
    msg = str(info.value)
    nodes = [int(v) for v in msg.split("cycle ")[1].split(" ")[0].split("-")]
    assert nodes[0] == nodes[-1] and len(set(nodes[:-1])) == len(nodes) - 1 >= 3
    steps = list(zip(nodes, nodes[1:], strict=False))
    assert all(graph.has_edge(a, b) for a, b in steps)
    assert frozenset(edges[k]) in {frozenset(s) for s in steps}
    total = float(msg.split("add up to ")[1].split(",")[0])
    sign = 1.0 if tuple(edges[k]) in steps else -1.0
    assert total == pytest.approx(sign * bump, abs=1e-4)


@SETTINGS
@given(st.integers(2, 12), st.data())
def test_components_named_like_networkx(n, data):
    pairs = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1)]
    edges = data.draw(st.lists(st.sampled_from(pairs), unique=True, max_size=2 * n))
    graph = nx.Graph()
    graph.add_nodes_from(range(1, n + 1))
    graph.add_edges_from(edges)
    comps = sorted((sorted(c) for c in nx.connected_components(graph)), key=lambda c: c[0])
    if len(comps) == 1:
        Formation(n, edges)
        return
    text = "; ".join("{" + ", ".join(map(str, c)) + "}" for c in comps)
    with pytest.raises(GraphError, match=f"disconnected: {len(comps)} components "
                                         + text.replace("{", r"\{").replace("}", r"\}")):
        Formation(n, edges)


def test_graph_property_and_oriented_offsets():
    fm = Formation(3, [(1, 2), (3, 2)], [0.5, 0.25])
    assert fm.oriented_offset(1, 2) == 0.5 and fm.oriented_offset(2, 3) == -0.25
    with pytest.raises(GraphError, match="1-3 is not an edge"):
        fm.oriented_offset(1, 3)
    assert sorted(fm.graph.edges) == [(1, 2), (2, 3)]
    assert fm.graph.edges[3, 2]["delta"] == 0.25
