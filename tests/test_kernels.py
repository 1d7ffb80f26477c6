"""The compiled RK4 (coopgvf.engine.compiled_rk4) computes what the numpy engine computes."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import paper2d_system, paper3d_system
from coopgvf import (
    Aircraft,
    Circle,
    CooperativeSystem,
    ExpressionTransform,
    Formation,
    GuidingField,
    Helix,
    Static,
    Trefoil,
    Unicycle,
    simulate,
    simulate_batch,
)
from coopgvf.engine.solvers import RK4
from coopgvf.errors import SimulationError

KW = {"output_interval": 0.05}
FIELDS = ["position", "theta", "target_state", "path_error", "coordination_error", "field_norm"]


def assert_same(a, b, atol=1e-12):
    assert a.status == b.status
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    for name in FIELDS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=atol, err_msg=name)


@pytest.mark.parametrize(
    "system",
    [
        paper2d_system(),
        paper3d_system(),
        paper2d_system(field=GuidingField(Trefoil(dim=2), k=[2.0, 0.5], g=0.5, g_x=[1.5, 1.0],
                                          direction=-1)),
        CooperativeSystem(
            GuidingField(Helix(1.0, 2.0), k=1.0),
            Aircraft([0, 0, 0], [0.1, -0.2, 0.3], ["1", "0", "0.1*cos(t)"],
                     ["0.05*sin(t)", "0.02", "0.1"]),
            positions=np.arange(15.0).reshape(5, 3) / 5, thetas=np.linspace(0, 1, 5),
            formation=Formation.chain(5, 0.3), k_c=2.0,
        ),
        CooperativeSystem(
            GuidingField(Circle(2.0)), Unicycle([1, 1], 0.0, "1 + 0.2*t", "0.3"),
            positions=np.random.default_rng(1).uniform(-3, 3, (12, 2)), thetas=np.zeros(12),
            formation=Formation.ring(12), k_c=1.0,
        ),
    ],
    ids=["paper-2d", "paper-3d", "trefoil-gains", "helix-aircraft-chain", "ring-12"],
)
def test_compiled_equals_numpy(system):
    fast = simulate(system, 3.0, RK4(0.01, "compiled"), **KW)
    slow = simulate(system, 3.0, RK4(0.01, "numpy"), **KW)
    assert_same(fast, slow)
    assert fast.nfev == slow.nfev == 4 * 300


def test_auto_engine_falls_back_for_general_transforms():
    tf = ExpressionTransform(["x*(1 + 0.1*t)", "y"], zeta_names=["x_d", "y_d", "psi"])
    system = CooperativeSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]), [[2.0, 0.0]],
                               [0.0], transform=tf)
    res = simulate(system, 1.0, RK4(0.01), **KW)  # auto: numpy engine
    assert res.success
    with pytest.raises(SimulationError, match="engine 'compiled' needs"):
        simulate(system, 1.0, RK4(0.01, "compiled"), **KW)
    with pytest.raises(SimulationError, match="engine must be one of 'auto', 'compiled', "
                                              "'numpy', got 'gpu'"):
        RK4(0.01, "gpu")


def test_batch_equals_runs_one_by_one():
    rng = np.random.default_rng(7)
    systems = [
        paper2d_system(positions=rng.uniform(-3, 3, (2, 2))),
        paper2d_system(field=GuidingField(Circle(1.5), k=2.0), k_c=0.5),
        paper2d_system(kinematics=Unicycle([1, 0], 0.3, "0.5", "0.1*cos(t)")),
        paper2d_system(positions=rng.uniform(-3, 3, (3, 2)), thetas=[0, 1, 2],
                       formation=Formation.ring(3)),
    ]
    batch = simulate_batch(systems, 4.0, RK4(0.01), output_interval=0.1)
    assert len(batch) == len(systems)
    for s, b in zip(systems, batch, strict=True):
        alone = simulate(s, 4.0, RK4(0.01, "numpy"), output_interval=0.1)
        assert_same(b, alone)


def test_batch_validation():
    with pytest.raises(SimulationError, match="whole number of steps"):
        simulate_batch([paper2d_system()], 1.005, RK4(0.01))
    with pytest.raises(SimulationError, match="whole multiple"):
        simulate_batch([paper2d_system()], 1.0, RK4(0.01), output_interval=0.015)
    with pytest.raises(Exception, match="one dimension"):
        simulate_batch([paper2d_system(), paper3d_system()], 1.0, RK4(0.01))


def test_compiled_failure_non_finite_names_time_and_agent():
    system = paper2d_system(kinematics=Unicycle([0, 0], 0.0, "sqrt(1 - t)", 0.0))
    fast = simulate(system, 2.0, RK4(0.01, "compiled"), **KW)
    assert fast.status == "failed" and "t = " in fast.message
    assert fast.t[-1] <= 1.0 + 1e-9 and len(fast.t) > 10


def test_compiled_failure_pitch_keeps_partial_results():
    system = CooperativeSystem(GuidingField(Helix()), Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0],
                                                               [0, 1, 0]), [[1.0, 0.0, 0.0]], [0.0])
    fast = simulate(system, 3.0, RK4(0.01, "compiled"), **KW)
    slow = simulate(system, 3.0, RK4(0.01, "numpy"), **KW)
    assert fast.status == slow.status == "failed"
    assert "pitch" in fast.message
    n = min(len(fast.t), len(slow.t))
    assert abs(len(fast.t) - len(slow.t)) <= 1
    np.testing.assert_allclose(fast.position[:n], slow.position[:n], atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_parallel_loop_for_large_swarms_equals_numpy(dim, monkeypatch):
    from coopgvf.engine.compiled_rk4 import PARALLEL_THRESHOLD, threads

    monkeypatch.setenv("COOPGVF_THREADS", "3")  # threads even on a one-core machine
    n = PARALLEL_THRESHOLD
    assert threads(n) == 3 and threads(n - 1) == 1
    rng = np.random.default_rng(3)
    if dim == 2:
        system = paper2d_system(positions=rng.uniform(-3, 3, (n, 2)), thetas=np.zeros(n),
                                formation=Formation.ring(n))
    else:
        system = paper3d_system(positions=rng.uniform(-2, 2, (n, 3)), thetas=np.zeros(n),
                                formation=Formation.chain(n, 0.01))
    fast = simulate(system, 0.3, RK4(0.01, "compiled"), output_interval=0.1)
    slow = simulate(system, 0.3, RK4(0.01, "numpy"), output_interval=0.1)
    assert_same(fast, slow)


def test_general_trig_path_terms_sharing_and_mixing_frequencies():
    """Terms of one frequency in one coordinate, a frequency shared by coordinates, a zero
    frequency and a slope: the kernel gathers terms by frequency, the numpy engine does not."""
    from coopgvf.model.paths import TrigPath

    path = TrigPath([0.3, -0.2, 0.1], [0.0, 0.0, 0.05],
                    [[1.0, 0.5, 0.2], [0.8, 0.0, 0.3], [0.4, 0.1, 0.0]],
                    [[1.0, 1.0, 0.0], [1.0, 2.0, 3.0], [2.0, 0.0, 1.0]],
                    [[0.0, 1.3, 0.4], [-1.0, 0.0, 0.2], [0.7, 0.5, 0.0]])
    system = paper3d_system(field=GuidingField(path, k=[1.0, 2.0, 0.5], g=0.7))
    fast = simulate(system, 2.0, RK4(0.01, "compiled"), **KW)
    slow = simulate(system, 2.0, RK4(0.01, "numpy"), **KW)
    assert_same(fast, slow)


def test_frequency_groups_reproduce_the_path():
    from coopgvf.model.compiled import frequency_groups

    path = Trefoil(dim=2)
    theta = np.linspace(-3, 7, 41)
    f = np.tile(path._offset[:, None], (1, theta.size)) + path._slope[:, None] * theta
    d = np.tile(path._slope[:, None], (1, theta.size))
    for w, coef in frequency_groups(path):
        u, v = np.cos(w * theta), np.sin(w * theta)
        f += coef[:, :1] * u - coef[:, 1:2] * v
        d -= coef[:, 2:3] * v + coef[:, 3:4] * u
    np.testing.assert_allclose(f.T, path.evaluate(theta), atol=1e-13)
    np.testing.assert_allclose(d.T, path.derivative(theta), atol=1e-13)


def test_threads_setting_is_checked(monkeypatch):
    from coopgvf.engine.compiled_rk4 import PARALLEL_THRESHOLD, threads
    from coopgvf.errors import CoopGVFError

    monkeypatch.setenv("COOPGVF_THREADS", "two")
    with pytest.raises(CoopGVFError, match=r"COOPGVF_THREADS must be a whole number.*'two'"):
        threads(PARALLEL_THRESHOLD)
    monkeypatch.delenv("COOPGVF_THREADS")
    assert threads(PARALLEL_THRESHOLD) >= 1


def test_without_the_compiled_kernel_runs_fall_back_to_numpy(monkeypatch):
    """A machine without a C compiler at install: the same results, from the numpy engine."""
    from coopgvf.engine import compiled_rk4 as kernels

    system = paper2d_system()
    expected = simulate(system, 1.0, RK4(0.01, "numpy"), **KW)
    monkeypatch.setattr(kernels, "_KERNEL", [None])
    assert not kernels.available()
    assert_same(simulate(system, 1.0, RK4(0.01), **KW), expected, atol=0)
    with pytest.raises(SimulationError, match="compiled kernel is not built"):
        simulate(system, 1.0, RK4(0.01, "compiled"), **KW)
    (batch,) = simulate_batch([system], 1.0, RK4(0.01), output_interval=0.05)
    assert_same(batch, expected, atol=0)


def test_the_compiled_kernel_is_built():
    """The install builds it (CI machines have a C compiler): without it, runs are slow."""
    from coopgvf.engine import compiled_rk4 as kernels

    assert kernels.available()
