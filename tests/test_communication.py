"""Imperfect communication: sampled, delayed, lossy theta messages, dropouts, topology switches.

The paper's cases use rk4 with a 0.01 s step; 5 Hz broadcast, 100 ms delay and 20 % loss are
the issue's numbers. Tolerances are stated where they are used.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import xarray as xr

from conftest import paper2d_system, paper3d_system
from coopgvf import Circle, CooperativeSystem, Formation, GuidingField, Static
from coopgvf.engine import solvers
from coopgvf.engine.communication import (
    STATUS_NAMES,
    Communication,
    CommunicationLog,
    Dropout,
    TopologySwitch,
    communication_log_to_xarray,
    simulate_with_communication,
)
from coopgvf.engine.simulate import simulate
from coopgvf.errors import CoopGVFError, ScenarioError, SimulationError
from coopgvf.scenario import dump_scenario, load_scenario, load_text
from coopgvf.scenario.runner import run, run_with_log

STEP = 0.01
ISSUE = {"rate": 5.0, "delay": 0.1, "loss": 0.2}  # 200 ms broadcast, 100 ms delay, 20 % loss


def last_error(result, seconds: float = 5.0) -> float:
    """Largest |theta_i - theta_j - Delta_ij| over every edge and the last ``seconds``."""
    last = result.t >= result.t[-1] - seconds - 1e-9
    return float(np.max(np.abs(result.coordination_error[last])))


def circle_system(n: int = 3, thetas=None, k_c: float = 1.0, formation=None) -> CooperativeSystem:
    """A cheap time-invariant case: agents on a unit circle at rest, chain 1-2-..-n."""
    angles = np.linspace(0.0, 2.0, n)
    return CooperativeSystem(
        GuidingField(Circle(1.0)),
        Static([0.0, 0.0]),
        positions=np.c_[1.5 * np.cos(angles), 1.5 * np.sin(angles)],
        thetas=np.zeros(n) if thetas is None else thetas,
        formation=Formation.chain(n, 0.5) if formation is None else formation,
        k_c=k_c,
    )


# ----------------------------------------------------------------------------- ideal limit


@pytest.mark.parametrize(("make", "t_end"), [(paper2d_system, 15.0), (paper3d_system, 5.0)])
def test_continuous_communication_reproduces_the_ideal_run(make, t_end):
    system = make()
    ideal = simulate(system, t_end, solvers.RK4(STEP))
    res, log = simulate_with_communication(system, Communication("continuous"), t_end, step=STEP)
    assert res.success and ideal.success
    np.testing.assert_array_equal(res.t, ideal.t)
    np.testing.assert_allclose(res.theta, ideal.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.position, ideal.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.coordination_error, ideal.coordination_error, atol=1e-12)
    assert log.n_messages == 0 and res.attrs["communication_rate_hz"] == "continuous"


@pytest.mark.parametrize(("thetadot", "order"), [("guidance", 1), ("total", 2)])
def test_broadcast_at_every_step_converges_to_the_ideal_run(thetadot, order):
    """Broadcast at every step, no delay, no loss: the run tends to the ideal one as the step
    shrinks, at first order when messages carry the path-following rate (the consensus
    correction is left out of the estimate within a step) and at second order with the whole
    thetadot. Measured at t_end = 15 s: 6.1e-4 / 3.0e-4 rad (guidance) and 4.4e-5 / 1.1e-5
    (total) for steps 0.01 / 0.005."""
    system = paper2d_system()
    errors = []
    for step in (0.01, 0.005):
        ideal = simulate(system, 5.0, solvers.RK4(step))
        res, log = simulate_with_communication(
            system, Communication(1 / step, thetadot=thetadot), 5.0, step=step
        )
        assert log.summary()["delivered"] == log.n_messages == 2 * round(5.0 / step)
        errors.append(np.max(np.abs(res.theta - ideal.theta)))
    assert errors[0] < 1e-3
    assert 0.85 * 2**order < errors[0] / errors[1] < 1.15 * 2**order


def test_total_loss_equals_no_coordination():
    """Nothing is ever received: the consensus sum is empty, i.e. the run with k_c = 0."""
    system = paper2d_system()
    alone = simulate(paper2d_system(k_c=0.0), 5.0, solvers.RK4(STEP))
    res, log = simulate_with_communication(system, Communication(5.0, loss=1.0), 5.0, step=STEP)
    np.testing.assert_allclose(res.theta, alone.theta, rtol=0, atol=1e-12)
    assert log.summary()["lost"] == log.n_messages == 2 * 25


# ----------------------------------------------------------------------------- the issue's case


@pytest.mark.parametrize(("make", "t_end"), [(paper2d_system, 15.0), (paper3d_system, 20.0)])
@pytest.mark.slow
def test_paper_formations_converge_with_extrapolation_but_not_with_hold(make, t_end):
    """Measured (seed 0): 2-D 9.0e-5 rad with extrapolation, 9.7e-2 with hold; 3-D 2.7e-6
    and 2.0e-1 (docs/communication.md has the numbers over seeds)."""
    system = make()
    ext, log = simulate_with_communication(system, Communication(**ISSUE, seed=0), t_end, step=STEP)
    hold, _ = simulate_with_communication(
        system, Communication(**ISSUE, seed=0, estimator="hold"), t_end, step=STEP
    )
    assert ext.success and hold.success
    assert last_error(ext) < 1e-3
    assert last_error(hold) > 3e-2  # a held value lags by its age at ~1 rad/s
    # losses happen at the rate asked for (binomial, 4 sigma)
    s = log.summary()
    n = s["sent"]
    assert abs(s["lost"] - 0.2 * n) < 4 * np.sqrt(0.16 * n)
    assert s["delivered"] == n - s["lost"]
    assert ext.attrs["messages_sent"] == n and ext.attrs["messages_lost"] == s["lost"]


@pytest.mark.slow
def test_extrapolating_the_total_rate_is_unstable_for_a_high_coordination_gain():
    """Why messages carry the path-following rate: extrapolating the sender's whole thetadot
    (consensus correction included) over the message's age overshoots when k_c * age ~ 1;
    the paper's 3-D case (k_c = 5) then diverges at 5 Hz, 100 ms, no loss."""
    system = paper3d_system()
    comm = Communication(5.0, 0.1, thetadot="total")
    res, _ = simulate_with_communication(system, comm, 8.0, step=STEP)
    late = np.abs(res.coordination_error[res.t >= 6.0])
    assert not res.success or not np.all(late < 1.0)
    good, _ = simulate_with_communication(system, Communication(5.0, 0.1), 8.0, step=STEP)
    assert np.max(np.abs(good.coordination_error[good.t >= 6.0])) < 1e-2


def test_same_seed_same_run_and_another_seed_another_run():
    system = paper2d_system()
    kw = {"rate": 5.0, "delay": 0.05, "jitter": 0.3, "loss": 0.3, "stagger": True}
    a, log_a = simulate_with_communication(system, Communication(**kw, seed=7), 4.0, step=STEP)
    b, log_b = simulate_with_communication(system, Communication(**kw, seed=7), 4.0, step=STEP)
    c, log_c = simulate_with_communication(system, Communication(**kw, seed=8), 4.0, step=STEP)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.position, b.position)
    for name in ("link", "t_sent", "t_received", "t_applied", "theta", "thetadot", "status"):
        np.testing.assert_array_equal(getattr(log_a, name), getattr(log_b, name))
    assert not np.array_equal(log_a.status, log_c.status)
    assert not np.array_equal(a.theta, c.theta)


# ----------------------------------------------------------------------------- the log


def test_log_records_when_each_value_was_received():
    system = paper2d_system()
    comm = Communication(5.0, 0.1, loss=0.2, jitter=0.5, seed=3)
    res, log = simulate_with_communication(system, comm, 6.0, step=STEP)
    assert isinstance(log, CommunicationLog) and log.links == ((2, 1), (1, 2))
    arrived = ~np.isnan(log.t_received)
    lag = log.t_received[arrived] - log.t_sent[arrived]
    assert np.all(lag >= 0.1 - 1e-12) and np.all(lag <= 0.6 + 1e-12)
    applied = log.t_applied[arrived & ~np.isnan(log.t_applied)]
    received = log.t_received[arrived & ~np.isnan(log.t_applied)]
    assert np.all(applied >= received - 1e-9) and np.all(applied - received < STEP + 1e-9)
    # broadcasts at k / rate, both agents together
    np.testing.assert_allclose(np.unique(log.t_sent), np.arange(30) * 0.2, atol=1e-12)
    # the theta sent is the sender's theta at the sending time (stored at every step)
    rows = np.rint(log.t_sent / STEP).astype(int)
    np.testing.assert_allclose(log.theta, res.theta[rows, log.tail - 1], atol=1e-12)
    # a jitter longer than the period reorders messages: late old ones are ignored
    s = log.summary()
    assert s["stale"] > 0
    assert s["sent"] == sum(s[name] for name in STATUS_NAMES)
    # the values used on a link, in order of arrival, are ever newer
    for sender, receiver in log.links:
        used = log.received(sender, receiver)
        order = np.argsort(used["t_received"], kind="stable")
        assert np.all(np.diff(used["t_sent"][order]) > 0)
    counts = log.link_counts()
    assert counts["sent"].sum() == s["sent"] and counts["lost"].sum() == s["lost"]
    with pytest.raises(CoopGVFError, match="no link 1 -> 1"):
        log.received(1, 1)


def test_log_and_result_are_saved_as_netcdf(tmp_path):
    system = paper2d_system()
    res, log = simulate_with_communication(system, Communication(**ISSUE, seed=1), 2.0, step=STEP)
    ds = communication_log_to_xarray(log)
    assert ds.sizes["message"] == log.n_messages and ds.sizes["link"] == 2
    for name in ("tail", "head", "t_sent", "t_received", "theta", "status"):
        assert ds[name].dims == ("message",)
    ds.to_netcdf(tmp_path / "communication.nc", engine="netcdf4")
    with xr.open_dataset(tmp_path / "communication.nc", engine="netcdf4") as back:
        np.testing.assert_array_equal(back["t_received"].values, log.t_received)
        np.testing.assert_array_equal(back["head"].values, log.head)
        assert back.attrs["messages_lost"] == log.summary()["lost"]
    res.to_xarray().to_netcdf(tmp_path / "results.nc", engine="netcdf4")
    assert res.attrs["communication_loss"] == 0.2 and res.attrs["communication_delay_s"] == 0.1


# ----------------------------------------------------------------------------- timeouts, dropouts


def test_a_neighbour_not_heard_within_the_timeout_leaves_the_sum():
    """Agent 2 leaves at 1 s; its last message was sent at 0.8 s (no delay), so with a
    0.3 s timeout agent 1 is alone from 1.1 s on: it then moves exactly as a lone agent."""
    system = circle_system(2, thetas=[0.0, 2.0])
    comm = Communication(5.0, timeout=0.3, dropouts=[Dropout(2, 1.0)])
    res, log = simulate_with_communication(system, comm, 5.0, step=STEP)
    k = round(2.0 / STEP)
    lone = CooperativeSystem(system.field, Static([0.0, 0.0]), positions=res.position[k, :1],
                             thetas=res.theta[k, :1])
    ref = simulate(lone, 3.0, solvers.RK4(STEP))
    np.testing.assert_allclose(res.theta[k:, 0], ref.theta[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.position[k:, 0], ref.position[:, 0], rtol=0, atol=1e-12)
    # with a long timeout agent 1 keeps steering by agent 2's extrapolated theta
    keep, _ = simulate_with_communication(
        system, Communication(5.0, timeout=100.0, dropouts=[Dropout(2, 1.0)]), 5.0, step=STEP
    )
    assert np.max(np.abs(keep.theta[k:, 0] - ref.theta[:, 0])) > 1e-3
    # the agent that left is frozen and silent; what is sent to it is discarded
    assert np.ptp(res.theta[res.t >= 1.0, 1]) == 0.0
    assert np.all(np.ptp(res.position[res.t >= 1.0, 1], axis=0) == 0.0)
    assert not np.any((log.tail == 2) & (log.t_sent >= 1.0))
    to_two = (log.head == 2) & (log.t_sent >= 1.0)
    assert np.all(log.status[to_two] == STATUS_NAMES.index("discarded"))


@pytest.mark.slow
def test_a_dropout_splits_the_3d_chain_as_the_graph_predicts_and_it_recovers():
    """Chain 1-2-3-4; agent 2 is away from 8 s to 12 s. The active graph is then {1}, {3, 4}:
    edge 3-4 stays coordinated (measured 2e-4 rad at 9-10 s, 3e-5 at 10-11 s), edges 1-2
    and 2-3 are not controlled (agent 2 is frozen while the others move at ~1 rad/s); after
    the rejoin every edge is back below 1e-3 rad by 23 s (measured 1.6e-4)."""
    system = paper3d_system()
    comm = Communication(**ISSUE, seed=0, dropouts=[Dropout(2, 8.0, 12.0)])
    res, log = simulate_with_communication(system, comm, 25.0, step=STEP)
    assert res.success
    groups = sorted(sorted(c) for c in nx.connected_components(comm.active_graph(system.formation,
                                                                                 10.0)))
    assert groups == [[1], [3, 4]]
    inside = [k for k, (i, j) in enumerate(system.formation.edges)
              if any({i, j} <= set(g) for g in groups)]
    assert inside == [2]  # edge 3-4
    away = (res.t >= 9.5) & (res.t < 12.0)
    e = np.abs(res.coordination_error)
    assert np.max(e[away, 2]) < 1e-3
    assert np.all(e[(res.t >= 11.0) & (res.t < 12.0), :2] > 2.5)  # ~1 rad/s times 3-4 s
    assert np.ptp(res.theta[(res.t >= 8.0) & (res.t <= 12.0), 1]) == 0.0
    assert not np.any((log.tail == 2) & (log.t_sent >= 8.0) & (log.t_sent < 12.0))
    assert np.any((log.tail == 2) & (log.t_sent >= 12.0))
    assert last_error(res, 2.0) < 1e-3
    whole = sorted(sorted(c) for c in nx.connected_components(comm.active_graph(system.formation,
                                                                                12.0)))
    assert whole == [[1, 2, 3, 4]]


def test_continuous_communication_with_a_dropout_holds_then_drops_the_neighbour():
    """Continuous: agent 3 leaves at 2 s; agent 2 keeps its last values for the 0.5 s timeout,
    then 1-2 is a two-agent formation on its own (checked exactly over 3-4 s); after the
    rejoin at 4 s the chain converges again."""
    system = circle_system(3, thetas=[0.0, 1.0, 3.0])
    comm = Communication(None, timeout=0.5, dropouts=[Dropout(3, 2.0, 4.0)])
    res, log = simulate_with_communication(system, comm, 16.0, step=STEP)
    assert res.success and log.n_messages == 0
    assert np.ptp(res.theta[(res.t >= 2.0) & (res.t <= 4.0), 2]) == 0.0
    k = round(3.0 / STEP)
    pair = CooperativeSystem(system.field, Static([0.0, 0.0]), positions=res.position[k, :2],
                             thetas=res.theta[k, :2], formation=Formation.chain(2, 0.5), k_c=1.0)
    ref = simulate(pair, 1.0, solvers.RK4(STEP))
    np.testing.assert_allclose(res.theta[k : k + 101, :2], ref.theta, rtol=0, atol=1e-12)
    held, _ = simulate_with_communication(  # a long timeout keeps steering by the held value
        system, Communication(None, timeout=10.0, dropouts=[Dropout(3, 2.0, 4.0)]), 4.0,
        step=STEP,
    )
    assert np.max(np.abs(held.theta[k:, 1] - ref.theta[:, 1])) > 1e-3
    assert np.max(np.abs(res.coordination_error[-1])) < 1e-3


# ----------------------------------------------------------------------------- topology


def test_topology_switch_couples_an_edge_only_when_it_is_on():
    """Chain 1-2-3 with only 1-2 on until 4 s: 2-3 keeps its initial 3.1 rad error, then
    converges (measured 3.4e-4 rad over 11-12 s)."""
    system = circle_system(3, thetas=[0.0, 0.0, 3.0], k_c=3.0)
    comm = Communication(
        10.0, 0.05, loss=0.1, seed=2,
        topology=[TopologySwitch(0.0, [(1, 2)]), TopologySwitch(4.0, [(2, 1), (3, 2)])],
    )
    res, log = simulate_with_communication(system, comm, 12.0, step=STEP)
    on_23 = comm.active_edges(system.formation, 5.0)
    assert on_23.tolist() == [True, True] and comm.active_edges(system.formation, 1.0).tolist() \
        == [True, False]
    before = (res.t > 3.0) & (res.t < 4.0)
    e = np.abs(res.coordination_error)
    assert np.max(e[before, 0]) < 2e-2 and np.min(e[before, 1]) > 3.0  # 2-3 not coordinated
    assert np.max(e[res.t >= 11.0]) < 1e-3
    on_link = ((log.tail == 3) & (log.head == 2)) | ((log.tail == 2) & (log.head == 3))
    assert not np.any(on_link & (log.t_sent < 4.0)) and np.any(on_link & (log.t_sent >= 4.0))


# ----------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rate": 0.0}, r"rate must be a finite number > 0 Hz"),
        ({"rate": "fast"}, r"rate must be a number of Hz or 'continuous'"),
        ({"rate": 5.0, "delay": -0.1}, r"delay must be a finite number >= 0"),
        ({"rate": 5.0, "loss": 1.2}, r"loss must be a probability between 0 and 1"),
        ({"rate": 5.0, "estimator": "zoh"}, r"estimator must be one of extrapolate, hold"),
        ({"rate": 5.0, "thetadot": "x"}, r"thetadot must be one of guidance, total"),
        ({"rate": 5.0, "seed": -1}, r"seed must be an integer >= 0"),
        ({"rate": 5.0, "timeout": 0.0}, r"timeout must be > 0"),
        ({"rate": None, "loss": 0.1}, r"continuous communication has no delay, jitter or loss"),
        ({"rate": 5.0, "dropouts": [(1, 2.0, 1.0)]}, r"rejoin = 1.0 s must be after leave"),
        ({"rate": 5.0, "dropouts": [(1, 1.0, 3.0), (1, 2.0, 4.0)]}, r"dropouts of agent 1 overlap"),
        ({"rate": 5.0, "topology": [(2.0, [(1, 2)]), (1.0, [(1, 2)])]},
         r"topology switch times must increase"),
    ],
)
def test_communication_refuses_bad_settings(kwargs, match):
    rate = kwargs.pop("rate")
    with pytest.raises(CoopGVFError, match=match):
        Communication(rate, **kwargs)


@pytest.mark.parametrize(
    ("comm", "step", "match"),
    [
        (Communication(3.0), STEP, r"broadcast period 1/rate = 0.333333 s must be a whole"),
        (Communication(5.0, dropouts=[(3, 1.0)]), STEP, r"dropouts.0.agent: there is no agent 3"),
        (Communication(5.0, topology=[(1.0, [(1, 3)])]), STEP, r"1-3 is not an edge"),
        (Communication(5.0), None, r"needs a fixed RK4 step"),
    ],
)
def test_simulation_refuses_settings_that_do_not_fit_the_system(comm, step, match):
    with pytest.raises(CoopGVFError, match=match):
        simulate_with_communication(paper2d_system(), comm, 1.0, step=step)


def test_simulation_refuses_systems_with_more_states():
    class Extra(CooperativeSystem):
        @property
        def state_size(self) -> int:
            return super().state_size + 1

    system = paper2d_system()
    extra = Extra(system.field, system.kinematics, system.positions, system.thetas,
                  system.formation, system.k_c)
    with pytest.raises(SimulationError, match="1 more states"):
        simulate_with_communication(extra, Communication(5.0), 1.0, step=STEP)


def test_simulation_refuses_a_bad_output_interval():
    with pytest.raises(SimulationError, match=r"whole multiple of solver\.step"):
        simulate_with_communication(paper2d_system(), Communication(5.0), 1.0, step=STEP,
                                    output_interval=0.015)


# ----------------------------------------------------------------------------- scenarios

RK4 = ["solver.method=rk4", "solver.step=0.01"]


def test_scenario_section_runs_through_the_communication_model():
    sc = load_scenario("paper-2d", [*RK4, "t_end=3", "communication.rate=5",
                                    "communication.delay=0.1", "communication.loss=0.2",
                                    "communication.seed=4",
                                    "communication.dropouts=[{agent = 2, leave = 1, rejoin = 2}]"])
    assert sc.communication.estimator == "extrapolate" and sc.communication.timeout == 1.0
    result = run(sc)
    again, log = run_with_log(sc)
    direct, _ = simulate_with_communication(
        sc.build_system(),
        Communication(5.0, 0.1, loss=0.2, seed=4, dropouts=[Dropout(2, 1.0, 2.0)]),
        3.0, step=STEP,
    )
    np.testing.assert_array_equal(result.theta, direct.theta)
    np.testing.assert_array_equal(again.theta, direct.theta)
    assert result.attrs["messages_sent"] == log.n_messages > 0


def test_continuous_scenario_equals_the_plain_rk4_scenario():
    plain = run(load_scenario("paper-2d", [*RK4, "t_end=3"]))
    comm = run(load_scenario("paper-2d", [*RK4, "t_end=3", "communication.rate=continuous"]))
    np.testing.assert_allclose(comm.theta, plain.theta, rtol=0, atol=1e-12)


def test_scenario_without_the_section_is_unchanged():
    sc = load_scenario("paper-2d")
    assert sc.communication is None
    assert "communication" not in dump_scenario(sc)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (["communication.rate=5", "communication.loss=1.5"],
         r"communication.loss: must be a probability between 0 and 1, got 1.5"),
        (["communication.rate=5", "communication.delay=-1"], r"communication.delay: must be >= 0"),
        (["communication.rate=0"], r'communication.rate: must be > 0 Hz, or "continuous"'),
        (["communication.rate=fast"],
         r'communication.rate: must be a number of Hz or "continuous"'),
        (["communication.loss=0.1"], r"missing required key 'rate' in communication"),
        (["communication.rate=5", "communication.lost=0.1"],
         r"unknown key 'lost' in communication \(did you mean 'loss'\?\)"),
        (["communication.rate=5", "communication.estimator=zoh"],
         r"communication.estimator: must be 'extrapolate' or 'hold'"),
        (["communication.rate=5", "communication.dropouts=[{agent = 3, leave = 1.0}]"],
         r"communication.dropouts.0.agent: there is no agent 3; agents are numbered 1..2"),
        (["communication.rate=5", "communication.dropouts=[{agent = 1, leave = 2, rejoin = 1}]"],
         r"communication.dropouts.0: rejoin = 1 s must be after leave = 2 s"),
        (["communication.rate=5", "communication.topology=[{time = 1, edges = [[1, 3]]}]"],
         r"communication.topology.0.edges: 1-3 is not one of the edges"),
        (["communication.rate=5",
          "communication.topology=[{time = 2, edges = [[1, 2]]}, {time = 1, edges = []}]"],
         r"communication.topology.1.time: switch times must increase"),
        (["communication.rate=3"], r"communication: the broadcast period 1/rate = 0.333333 s"),
        (["communication.rate=continuous", "communication.loss=0.1"],
         r"communication.rate: continuous communication has no delay, jitter or loss"),
    ],
)
def test_scenario_refuses_bad_communication(overrides, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario("paper-2d", [*RK4, *overrides])


def test_scenario_needs_the_fixed_step_solver():
    with pytest.raises(ScenarioError, match=r'solver.method: .* set solver.method = "rk4"'):
        load_scenario("paper-2d", ["communication.rate=5"])


def test_scenario_with_communication_round_trips():
    sc = load_scenario("paper-3d", [*RK4, "communication.rate=5", "communication.loss=0.2",
                                    "communication.dropouts=[{agent = 2, leave = 8, rejoin = 12}]",
                                    "communication.topology=[{time = 1, edges = [[1, 2]]}]"])
    assert load_text(dump_scenario(sc)) == sc


# ----------------------------------------------------------------------------- vehicles

#: Vehicles with ideal (continuous) communication against the run without [communication]:
#: the same laws, the consensus summed over links instead of edges (round-off only).
VEHICLE_TOL = 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-2d-unicycle", "paper-3d-fixed-wing"])
def test_vehicles_with_continuous_communication_equal_the_run_without(name):
    """The vehicle laws run on the communication engine: with ideal links the run (states,
    headings and commands) is the one without [communication]."""
    over = [*RK4, "t_end=4"]
    plain = run(load_scenario(name, over))
    comm = run(load_scenario(name, [*over, "communication.rate=continuous"]))
    assert comm.success and plain.success
    np.testing.assert_array_equal(comm.t, plain.t)
    for a, b in ((comm.position, plain.position), (comm.theta, plain.theta)):
        np.testing.assert_allclose(a, b, rtol=0, atol=VEHICLE_TOL * np.max(np.abs(b)))
    for key in ("heading", "turn_rate_command", "roll_command", "speed_command"):
        np.testing.assert_allclose(comm.extra[key][1], plain.extra[key][1], rtol=VEHICLE_TOL,
                                   atol=VEHICLE_TOL, equal_nan=True)
    assert comm.attrs["feasible"] == plain.attrs["feasible"]


@pytest.mark.slow
def test_unicycles_with_delays_and_loss_still_converge():
    """5 Hz, 100 ms delay, 20 % loss: paper-2d-unicycle still reaches its path and formation,
    and its recorded turn-rate commands are those the messages gave (not the ideal ones)."""
    over = [*RK4, "t_end=15"]
    ideal = run(load_scenario("paper-2d-unicycle", over))
    res, log = run_with_log(load_scenario("paper-2d-unicycle", [
        *over, "communication.rate=5", "communication.delay=0.1", "communication.loss=0.2"]))
    assert res.success and log.n_messages > 0 and res.attrs["messages_lost"] > 0
    assert np.max(res.path_error[-100:]) < 1e-3
    assert last_error(res) < 1e-3
    assert res.attrs["feasible"]
    w_comm, w_ideal = res.extra["turn_rate_command"][1], ideal.extra["turn_rate_command"][1]
    assert np.all(np.abs(w_comm) <= 8.0 + 1e-12)  # the unicycles' turn limit
    assert not np.allclose(w_comm, w_ideal, rtol=0, atol=1e-6)
    # at each sample the command is that of the coupling the agent applied: recomputed
    system = load_scenario("paper-2d-unicycle", over).build_system()
    y = np.concatenate([res.target_state, res.position.reshape(len(res.t), -1), res.theta,
                        res.extra["heading"][1]], axis=1)
    k = len(res.t) // 2
    free = system.commands(float(res.t[k]), y[k])
    assert not np.isclose(free["omega"], w_comm[k]).all()

