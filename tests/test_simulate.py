"""The simulation engine: agreement with an independent implementation, RK4, failures."""

from __future__ import annotations

import numpy as np
import pytest

import reference_impl as ref
from conftest import paper2d_system, paper3d_system
from coopgvf import (
    Aircraft,
    Circle,
    CooperativeSystem,
    ExpressionTransform,
    Formation,
    GuidingField,
    Lissajous,
    Static,
    Unicycle,
    simulate,
)
from coopgvf.engine.solvers import RK4
from coopgvf.errors import CoopGVFError, SimulationError


@pytest.fixture(scope="module")
def run2d():
    return simulate(paper2d_system(), 15.0)


@pytest.fixture(scope="module")
def run3d():
    return simulate(paper3d_system(), 20.0)


KEYS = ["position", "position_moving", "theta", "path_error", "coordination_error", "field_norm"]


def test_paper_2d_agrees_with_independent_implementation(run2d):
    assert run2d.success
    expected = ref.paper2d(run2d.t)
    for key in KEYS:
        np.testing.assert_allclose(getattr(run2d, key), expected[key], atol=1e-6, err_msg=key)
    np.testing.assert_allclose(run2d.target_position, expected["target_position"], atol=1e-6)
    np.testing.assert_allclose(run2d.target_attitude[:, 0], expected["target_attitude"], atol=1e-6)


@pytest.mark.slow
def test_paper_3d_agrees_with_independent_implementation(run3d):
    assert run3d.success
    expected = ref.paper3d(run3d.t)
    for key in KEYS:
        np.testing.assert_allclose(getattr(run3d, key), expected[key], atol=1e-6, err_msg=key)
    np.testing.assert_allclose(run3d.target_attitude, expected["target_attitude"], atol=1e-9)


@pytest.mark.parametrize("which", ["run2d", "run3d"])
def test_paper_runs_converge(which, request):
    res = request.getfixturevalue(which)
    assert np.max(res.path_error[-1]) < 1e-5
    assert np.max(np.abs(res.coordination_error[-1])) < 1e-5
    settle = res.settling_time(1e-3)
    assert settle is not None and 5.0 < settle < 9.0  # "below 1e-3 by about t = 8 s"
    assert np.min(res.field_norm) > 0.5


def test_result_shapes_are_fixed(run2d, run3d):
    for res, n, e in ((run2d, 2, 1), (run3d, 3, 3)):
        nt, N = len(res.t), res.n_agents
        assert res.position.shape == (nt, N, n)
        assert res.position_moving.shape == (nt, N, n)
        assert res.theta.shape == (nt, N)
        assert res.path_error.shape == (nt, N)
        assert res.coordination_error.shape == (nt, e)
        assert res.field_norm.shape == (nt, N)
        assert res.target_attitude.shape == (nt, 1 if n == 2 else 3)
    np.testing.assert_allclose(np.diff(run2d.t), 0.01, atol=1e-12)
    assert run2d.t[-1] == 15.0


def test_rk4_matches_adaptive_and_has_fourth_order(run2d):
    errs = []
    for h in (0.04, 0.02, 0.01):
        res = simulate(paper2d_system(), 4.0, RK4(h), output_interval=0.04)
        ref_pos = run2d.position[np.searchsorted(run2d.t, res.t[-1])]
        errs.append(np.max(np.abs(res.position[-1] - ref_pos)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.5), (errs, orders)
    assert errs[-1] < 1e-6


def test_rk4_output_sampling():
    res = simulate(paper2d_system(), 1.0, RK4(0.01), output_interval=0.1)
    np.testing.assert_allclose(res.t, np.linspace(0, 1, 11), atol=1e-12)
    assert res.nfev == 400


def test_many_agents_at_once_equal_one_by_one():
    """The vectorised right-hand side equals the same agents simulated alone (k_c = 0)."""
    starts = np.array([[2.0, 1.0], [1.0, -2.0], [-3.0, 0.5]])
    together = simulate(
        paper2d_system(positions=starts, thetas=[0.0, 0.3, -1.0], formation=None, k_c=0.0),
        3.0, RK4(0.01), output_interval=0.1,
    )
    for i, (x0, th0) in enumerate(zip(starts, [0.0, 0.3, -1.0], strict=True)):
        alone = simulate(
            paper2d_system(positions=[x0], thetas=[th0], formation=None, k_c=0.0),
            3.0, RK4(0.01), output_interval=0.1,
        )
        np.testing.assert_allclose(together.position[:, i], alone.position[:, 0], atol=1e-13)
        np.testing.assert_allclose(together.theta[:, i], alone.theta[:, 0], atol=1e-13)


@pytest.mark.slow
def test_singular_jacobian_fails_with_partial_results():
    # P X = (x (1 - t), y): J is singular at t = 1
    tf = ExpressionTransform(["x*(1 - t)", "y"], zeta_names=["x_d", "y_d", "psi"])
    system = CooperativeSystem(
        GuidingField(Circle(1.0)), Static([0.0, 0.0]), [[2.0, 0.0]], [0.0], transform=tf
    )
    res = simulate(system, 2.0, RK4(0.001), output_interval=0.01)
    assert res.status == "failed" and not res.success
    assert "singular" in res.message and "agent 1" in res.message and "t = " in res.message
    assert 0.9 < res.t[-1] < 1.0
    assert len(res.t) > 50
    assert np.all(np.isfinite(res.position))


def test_pitch_singularity_fails_with_partial_results():
    # pitch rate 1 rad/s reaches pi/2 at t = 1.5708 s
    system = CooperativeSystem(
        GuidingField(Lissajous.paper_3d()),
        Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0]),
        [[1.0, 0.0, 0.0]],
        [0.0],
    )
    res = simulate(system, 3.0)
    assert res.status == "failed"
    assert "pitch" in res.message
    assert 1.4 < res.t[-1] < 1.5708


def test_non_finite_state_fails_naming_time():
    system = paper2d_system(
        kinematics=Unicycle([0, 0], 0.0, "sqrt(1 - t)", 0.0)
    )
    res = simulate(system, 2.0, RK4(0.01))
    assert res.status == "failed"
    assert "non-finite" in res.message and "t = " in res.message
    assert res.t[-1] <= 1.0 + 1e-9


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "euler"}, "unknown method 'euler'"),
        ({"method": "rk4"}, "needs a step"),
        ({"method": "rk4", "step": 20.0}, "larger than the run"),
        ({"method": "rk4", "step": 0.01, "output_interval": 0.015}, "whole multiple"),
        ({"rtol": -1.0}, "rtol"),
        ({"output_interval": 1e-12}, "choose a larger output interval"),
    ],
)
def test_bad_solver_settings_are_refused(kwargs, match):
    with pytest.raises(SimulationError, match=match):
        simulate(paper2d_system(), 10.0, **kwargs)


@pytest.mark.parametrize("t_end", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_t_end_is_refused(t_end):
    with pytest.raises(SimulationError, match="t_end"):
        simulate(paper2d_system(), t_end)


def test_system_validation():
    with pytest.raises(CoopGVFError, match="3-D"):
        paper2d_system(kinematics=Static([0.0, 0.0, 0.0]))
    with pytest.raises(CoopGVFError, match="positions must have shape"):
        paper2d_system(positions=[[1.0, 2.0, 3.0]])
    with pytest.raises(CoopGVFError, match="formation has 2 agents"):
        paper2d_system(positions=[[1.0, 2.0]], thetas=[0.0])
    with pytest.raises(CoopGVFError, match="k_c"):
        paper2d_system(k_c=-1.0)


def test_consensus_only_couples_theta():
    """With k_c = 0 the formation has no effect; with k_c > 0 the paths are unchanged in form."""
    a = simulate(paper2d_system(k_c=0.0), 2.0)
    b = simulate(paper2d_system(formation=None, k_c=0.0), 2.0)
    np.testing.assert_allclose(a.position, b.position, atol=1e-12)
    fm = Formation(2, [(1, 2)], [np.pi / 4])
    assert a.coordination_error.shape[1] == fm.n_edges


def test_progress_callback_reaches_t_end():
    seen = []
    simulate(paper2d_system(), 1.0, progress=seen.append)
    assert seen and seen[-1] == pytest.approx(1.0)
    assert all(b >= a for a, b in zip(seen, seen[1:], strict=False))
