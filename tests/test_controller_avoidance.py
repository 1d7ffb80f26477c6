"""The on-board Controller's safety filter: the simulator's filter, for one agent."""

from __future__ import annotations

import dataclasses
import functools
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance import Avoidance
from coopgvf.model.controller import Controller
from coopgvf.model.vehicles import FixedWingModel
from coopgvf.scenario import load_scenario

#: A 3-D case: paper-3d's integrators around its aircraft target, with a sphere fixed in {P}.
PAPER_3D = ("paper-3d", "avoidance.separation=0.5",
            'avoidance.obstacles=[{center = [0.0, 0.0, 1.0], radius = 0.3, frame = "moving"}]')


@functools.cache
def system(name, *overrides):
    return load_scenario(name, list(overrides)).build_system()


def engine_commands(sys_, t, y):
    """The numpy engine's filtered commands: velocities, turn rates and statuses."""
    _, x, _ = sys_.split(y)
    N, n = x.shape
    if isinstance(sys_, VehicleSystem):
        out = sys_.commands(t, y)
        return out["xdot"], out["omega"], out["avoidance_status"], sys_.headings_of(y)
    m = sys_.kinematics.state_size
    xdot = sys_.rhs(t, y)[m:m + N * n].reshape(N, n)
    return xdot, np.full(N, np.nan), sys_.avoidance_status(t, y), np.full(N, np.nan)


def same(a, b) -> bool:
    """Two commands equal in every entry, bit for bit (NaN equal to NaN)."""
    return np.array_equal(a.velocity, b.velocity) and np.array_equal(
        np.array(a[1:], dtype=float), np.array(b[1:], dtype=float), equal_nan=True)


def random_state(sys_, rng, spread):
    """A random state: agents in a square of side ``spread`` (often within each other's
    sensing radius, sometimes closer than the separation), random thetas and headings."""
    y = sys_.initial_state().copy()
    m, N, n = sys_.kinematics.state_size, sys_.n_agents, sys_.dim
    y[:m] += rng.uniform(-0.5, 0.5, m)
    y[m:m + N * n] = rng.uniform(-spread / 2, spread / 2, N * n)
    y[m + N * n:m + N * (n + 1)] = rng.uniform(-3.0, 3.0, N)
    y[m + N * (n + 1):] = rng.uniform(-np.pi, np.pi, len(y) - m - N * (n + 1))
    return y


def controller_commands(sys_, t, y, compiled=True):
    zeta, x, theta = sys_.split(y)
    psi = sys_.headings_of(y) if isinstance(sys_, VehicleSystem) else np.full(len(x), np.nan)
    rows = np.column_stack([x, psi])
    for i in range(sys_.n_agents):
        ctrl = Controller.from_system(sys_, i + 1)
        if not compiled:
            ctrl.compiled = False  # the numpy laws, as the numpy engine's
        own = x[i] if np.isnan(psi[i]) else np.append(x[i], psi[i])
        nbr = {j: theta[j - 1] for j in ctrl.neighbours}
        others = rows[np.arange(len(x)) != i]
        if np.all(np.isnan(psi)) and (i % 2 or sys_.dim == 3):
            others = others[:, :sys_.dim]  # positions only: integrators
        yield ctrl, own, theta[i], zeta, nbr, others


@settings(max_examples=40, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1),
       case=st.sampled_from([("crossing-2d",), ("obstacle-2d",), PAPER_3D]),
       spread=st.sampled_from([1.0, 2.0, 4.0]), t=st.floats(0.0, 10.0))
def test_the_filtered_command_is_the_engines(seed, case, spread, t):
    sys_ = system(*case)
    y = random_state(sys_, np.random.default_rng(seed), spread)
    xdot, omega, status, psi = engine_commands(sys_, t, y)
    for compiled, tol in ((False, 1e-12), (True, 1e-9)):
        for i, (ctrl, own, th, zeta, nbr, others) in enumerate(
                controller_commands(sys_, t, y, compiled)):
            cmd = ctrl.evaluate(t, own, th, zeta, nbr, neighbours=others)
            assert cmd.filter_status == status[i]
            np.testing.assert_allclose(cmd.velocity, xdot[i], rtol=0, atol=tol)
            if not np.isnan(psi[i]):
                assert cmd.turn_rate == pytest.approx(omega[i], rel=0, abs=tol)
                assert cmd.speed == pytest.approx(np.hypot(*xdot[i]), rel=0, abs=tol)
            plain = ctrl._nominal(t, own, th, zeta, nbr)
            if cmd.filter_status == 0:  # kept: the field's command, exactly
                assert same(cmd, plain)
            else:
                assert not np.array_equal(cmd.velocity, plain.velocity)


@settings(max_examples=30, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1), t=st.floats(0.0, 10.0))
def test_no_neighbour_within_the_sensing_radius_leaves_the_command_exactly(seed, t):
    sys_ = system("crossing-2d")  # no obstacles
    rng = np.random.default_rng(seed)
    y = random_state(sys_, rng, 2.0)
    plain_sys = dataclasses.replace(sys_, avoidance=None)
    r = sys_.avoidance.sensing_radius
    for i, (ctrl, own, th, zeta, nbr, _) in enumerate(controller_commands(sys_, t, y)):
        angle = rng.uniform(0, 2 * np.pi, 4)
        far = own[None, :2] + (r * (1 + 1e-9) + rng.uniform(0, 3, (4, 1))) * np.column_stack(
            [np.cos(angle), np.sin(angle)])
        cmd = ctrl.evaluate(t, own, th, zeta, nbr, neighbours=far)
        plain = Controller.from_system(plain_sys, i + 1).evaluate(t, own, th, zeta, nbr)
        assert same(cmd, plain) and cmd.filter_status == 0
        np.testing.assert_array_equal(cmd.velocity, plain.velocity)
        # one neighbour just inside the radius, in the way: the command changes
        ahead = plain.velocity / np.linalg.norm(plain.velocity)
        near = np.vstack([far, own[:2] + 0.6 * sys_.avoidance.separation * ahead])
        assert ctrl.evaluate(t, own, th, zeta, nbr, neighbours=near).filter_status != 0


def test_command_advances_theta_and_refuses_bad_neighbours():
    ctrl = load_scenario("obstacle-2d").controller(1)
    assert ctrl.avoidance is not None
    zeta = np.array([0.0, 0.0, np.pi / 4])
    own = [0.0, 0.75, 0.0]  # in front of the moving disc at (0, 1) in {P}
    cmd = ctrl.command(0.0, own, zeta, {2: 2.0}, neighbours=[[0.3, 0.75, np.pi]])
    assert cmd.filter_status in (1, 2) and ctrl.theta == cmd.theta
    for bad, words in [
        ([[0.0, 1.0, 0.0, 0.0]], "neighbours must have shape (M, 2) or (M, 3)"),
        ([0.0, 1.0], "neighbours must have shape"),
        ([[0.0, np.nan, 0.0]], "neighbours must be finite (a heading may be NaN: none), got row 1"),
        ([[0.0, 1.0, np.inf]], "neighbours must be finite"),
        ("near", "neighbours must be an array of numbers"),
    ]:
        with pytest.raises(CoopGVFError, match="^" + re.escape(words)):
            ctrl.evaluate(0.0, own, 0.0, zeta, None, neighbours=bad)
    with pytest.raises(CoopGVFError, match="own_state must be finite"):
        ctrl.evaluate(0.0, [np.nan, 0.0, 0.0], 0.0, zeta, None, neighbours=None)
    plain = load_scenario("paper-2d-unicycle").controller(1)
    with pytest.raises(CoopGVFError, match=r"^neighbours: agent 1's controller has no avoidance"):
        plain.evaluate(0.0, own, 0.0, zeta, None, neighbours=[[0.0, 0.0]])
    fw = load_scenario("paper-3d-fixed-wing").controller(1)
    with pytest.raises(CoopGVFError, match="fixed-wing"):
        Controller(fw.field, fw.kinematics, FixedWingModel(), avoidance=Avoidance(1.0, 1.0))


def test_a_50_hz_loop_of_controllers_keeps_the_separation():
    """crossing-2d flown by four on-board controllers at 50 Hz, each command held for the
    tick and the others' positions fresh at every tick: the least distance, checked at ten
    points per tick, stays above the separation (0.43 m is reached without the filter)."""
    sc = load_scenario("crossing-2d")
    sys_ = sc.build_system()
    N, rate, sub = sys_.n_agents, 50.0, 10
    ctrls = [sc.controller(i + 1, rate=rate) for i in range(N)]
    zeta, x, _ = sys_.split(sys_.initial_state())
    x = x.copy()
    least, changed = np.inf, 0
    for k in range(int(12.0 * rate)):
        thetas = {i + 1: c.theta for i, c in enumerate(ctrls)}
        cmds = [c.command(k / rate, x[i], zeta, thetas, neighbours=np.delete(x, i, axis=0))
                for i, c in enumerate(ctrls)]
        changed += sum(c.filter_status != 0 for c in cmds)
        v = np.array([c.velocity for c in cmds])
        for _ in range(sub):
            x += v / (rate * sub)
            d = np.linalg.norm(x[:, None] - x[None], axis=2)[~np.eye(N, dtype=bool)]
            least = min(least, float(np.min(d)))
    assert changed > 0
    assert least >= sys_.avoidance.separation


def test_neighbours_far_out_are_ignored_without_warnings():
    ctrl = load_scenario("obstacle-2d").controller(1)
    zeta, own = np.array([0.0, 0.0, np.pi / 4]), [0.0, 0.75, 0.0]
    near = [[0.3, 0.75, np.pi]]
    base = ctrl.evaluate(0.0, own, 0.0, zeta, None, neighbours=near)
    huge = ctrl.evaluate(0.0, own, 0.0, zeta, None,
                         neighbours=[[1e300, -1e300, 0.0], *near, [1e200, 5.0, np.nan]])
    assert same(base, huge) and base.filter_status != 0
