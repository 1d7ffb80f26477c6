"""Tests of the target kinematics ``zetadot = h(t, zeta)`` (docs/theory.md sections 1 and 6)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from conftest import hand_skew, rot_zyx
from coopgvf.errors import AttitudeSingularityError, CoopGVFError, TransformError
from coopgvf.model.formula import Formula
from coopgvf.model.targets import Aircraft, Prescribed, Static, TimeFunction, Unicycle
from coopgvf.model.transforms import Rigid2D, Rigid3D

SETTINGS = settings(max_examples=50, deadline=None, database=None)
coord = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
ang = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
small = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
time = st.floats(0.0, 20.0, allow_nan=False, allow_infinity=False)


def vec(elem, n):
    return st.lists(elem, min_size=n, max_size=n).map(np.array)


# --- Unicycle --------------------------------------------------------------------------------


@given(state=st.tuples(coord, coord, ang).map(np.array), t=time)
@SETTINGS
def test_unicycle_derivative_formula(state, t):
    tgt = Unicycle([0.0, 0.0], 0.0, speed="1 + 0.5*cos(t)", turn_rate=lambda s: 0.3 * s)
    v, w = 1 + 0.5 * np.cos(t), 0.3 * t
    np.testing.assert_allclose(
        tgt.derivative(t, state), [v * np.cos(state[2]), v * np.sin(state[2]), w], atol=1e-12
    )


def test_unicycle_paper_target():
    tgt = Unicycle([0.0, 0.0], np.pi / 4, speed=1.0, turn_rate="0.5*sin(t)")
    np.testing.assert_allclose(tgt.initial_state(), [0.0, 0.0, np.pi / 4])
    np.testing.assert_allclose(
        tgt.derivative(np.pi / 2, [1.0, 2.0, 0.0]), [1.0, 0.0, 0.5], atol=1e-15
    )
    assert tgt.state_names == ("x_d", "y_d", "psi")
    assert tgt.state_size == 3
    assert tgt.dim == 2
    assert isinstance(tgt.transform(), Rigid2D)


@pytest.mark.parametrize(("v", "w"), [(1.0, 0.5), (2.0, -0.3), (0.7, 1.7)])
def test_unicycle_constant_inputs_integrate_to_a_circle(v, w):
    x0, y0, psi0 = 1.0, -2.0, 0.4
    tgt = Unicycle([x0, y0], psi0, speed=v, turn_rate=w)
    t = np.linspace(0.0, 12.0, 49)
    sol = solve_ivp(tgt.derivative, (0.0, 12.0), tgt.initial_state(), t_eval=t,
                    rtol=1e-11, atol=1e-12)
    psi = psi0 + w * t
    x = x0 + v / w * (np.sin(psi) - np.sin(psi0))
    y = y0 - v / w * (np.cos(psi) - np.cos(psi0))
    np.testing.assert_allclose(sol.y, np.stack([x, y, psi]), atol=1e-8)
    # constant distance v/|w| from the centre of the circle
    cx, cy = x0 - v / w * np.sin(psi0), y0 + v / w * np.cos(psi0)
    np.testing.assert_allclose(np.hypot(sol.y[0] - cx, sol.y[1] - cy), v / abs(w), atol=1e-8)


# --- Aircraft --------------------------------------------------------------------------------


@given(
    state=st.tuples(coord, coord, coord, ang, st.floats(-1.5, 1.5), ang).map(np.array),
    t=time,
)
@SETTINGS
def test_aircraft_derivative_formula(state, t):
    ac = Aircraft(
        [0.0, 0.0, 1.0],
        [0.0, 0.0, np.pi / 4],
        ["1 + 0.1*sin(t)", "0.1*cos(t)", 0.1],
        [0.2, lambda s: -0.1 * s, "0.3*cos(2*t)"],
    )
    uvw = np.array([1 + 0.1 * np.sin(t), 0.1 * np.cos(t), 0.1])
    p, q, r = 0.2, -0.1 * t, 0.3 * np.cos(2 * t)
    roll, pitch, _ = state[3:]
    euler = [
        p + (q * np.sin(roll) + r * np.cos(roll)) * np.tan(pitch),
        q * np.cos(roll) - r * np.sin(roll),
        (q * np.sin(roll) + r * np.cos(roll)) / np.cos(pitch),
    ]
    out = ac.derivative(t, state)
    assert out.shape == (6,)
    np.testing.assert_allclose(out[:3], rot_zyx(state[3:]) @ uvw, atol=1e-12)
    np.testing.assert_allclose(out[3:], euler, atol=1e-9)


def test_aircraft_paper_target():
    ac = Aircraft([0, 0, 1], [0, 0, np.pi / 4], [1, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(ac.initial_state(), [0, 0, 1, 0, 0, np.pi / 4])
    np.testing.assert_allclose(
        ac.derivative(0.0, ac.initial_state()), [np.sqrt(0.5), np.sqrt(0.5), 0, 0, 0, 0],
        atol=1e-15,
    )
    assert ac.state_names == ("x_d", "y_d", "z_d", "roll", "pitch", "yaw")
    assert isinstance(ac.transform(), Rigid3D)


def test_aircraft_integration_constant_body_rates():
    """Constant body rates: C(t) = C0 expm(t [w]x) and position = x0 + int C(s) v ds."""
    att0 = np.array([0.1, -0.2, 0.3])
    w = np.array([0.2, 0.1, -0.4])
    v = np.array([1.0, 0.2, -0.1])
    ac = Aircraft([1.0, 2.0, 3.0], att0, list(v), list(w))
    t_end = 3.0
    sol = solve_ivp(ac.derivative, (0.0, t_end), ac.initial_state(), rtol=1e-11, atol=1e-12)
    end = sol.y[:, -1]
    c0 = rot_zyx(att0)
    np.testing.assert_allclose(rot_zyx(end[3:]), c0 @ expm(t_end * hand_skew(w)), atol=1e-8)
    # position: int_0^T C0 expm(s W) v ds, with the augmented-matrix trick
    aug = np.zeros((4, 4))
    aug[:3, :3] = hand_skew(w)
    aug[:3, 3] = v
    disp = c0 @ expm(t_end * aug)[:3, 3]
    np.testing.assert_allclose(end[:3], [1.0, 2.0, 3.0] + disp, atol=1e-8)


def test_aircraft_level_turn_is_a_circle():
    """Yaw rate only, level flight: a horizontal circle of radius u / r."""
    u, r = 2.0, 0.5
    ac = Aircraft([0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [u, 0, 0], [0, 0, r])
    t = np.linspace(0, 10, 21)
    sol = solve_ivp(ac.derivative, (0, 10), ac.initial_state(), t_eval=t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sol.y[0], u / r * np.sin(r * t), atol=1e-8)
    np.testing.assert_allclose(sol.y[1], u / r * (1 - np.cos(r * t)), atol=1e-8)
    np.testing.assert_allclose(sol.y[2], 5.0, atol=1e-10)
    np.testing.assert_allclose(sol.y[5], r * t, atol=1e-9)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-4])
def test_aircraft_attitude_singularity(pitch):
    ac = Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0.1, 0])
    with pytest.raises(AttitudeSingularityError, match="pitch"):
        ac.derivative(0.0, [0.0, 0.0, 0.0, 0.0, pitch, 0.0])
    # the constructor does not need the Euler rates
    Aircraft([0, 0, 0], [0, pitch, 0], [1, 0, 0], [0, 0, 0])


# --- Prescribed and Static -------------------------------------------------------------------


@given(t=time)
@SETTINGS
def test_prescribed_derivative_is_finite_difference_of_state(t):
    for tgt in (
        Prescribed(["5*cos(t)", "5*sin(t)", "t + pi/2"]),
        Prescribed(["t", "sin(t)**2", "1", "0.1*sin(t)", "0.2*cos(3*t)", "t**2/10"]),
    ):
        h = 1e-5
        fd = (tgt.state(t + h) - tgt.state(t - h)) / (2 * h)
        np.testing.assert_allclose(tgt.derivative(t, tgt.state(t)), fd, atol=1e-7 * (1 + t))


def test_prescribed_values_and_layout():
    tgt = Prescribed(["5*cos(t)", "5*sin(t)", "t + pi/2"])
    np.testing.assert_allclose(tgt.initial_state(), [5.0, 0.0, np.pi / 2])
    np.testing.assert_allclose(tgt.derivative(0.0, tgt.initial_state()), [0.0, 5.0, 1.0],
                               atol=1e-15)
    assert tgt.dim == 2 and tgt.state_names == Rigid2D.zeta_names
    tgt3 = Prescribed([1.0, 2, "t", 0, 0, Formula("t/2", ["t"])])
    assert tgt3.dim == 3 and tgt3.state_names == Rigid3D.zeta_names
    np.testing.assert_allclose(tgt3.state(2.0), [1, 2, 2, 0, 0, 1])
    np.testing.assert_allclose(tgt3.derivative(2.0, tgt3.state(2.0)), [0, 0, 1, 0, 0, 0.5])


@pytest.mark.parametrize(
    ("position", "attitude", "zeta0"),
    [
        ([1.0, 2.0], None, [1.0, 2.0, 0.0]),
        ([1.0, 2.0], 0.5, [1.0, 2.0, 0.5]),
        ([1.0, 2.0, 3.0], [0.1, 0.2, 0.3], [1.0, 2.0, 3.0, 0.1, 0.2, 0.3]),
    ],
)
def test_static_is_at_rest(position, attitude, zeta0):
    tgt = Static(position, attitude)
    np.testing.assert_array_equal(tgt.initial_state(), zeta0)
    np.testing.assert_array_equal(tgt.derivative(3.0, np.array(zeta0) + 1), np.zeros(len(zeta0)))
    assert tgt.state_size == len(zeta0)
    assert tgt.dim == len(position)
    # initial_state returns a copy
    tgt.initial_state()[0] = 99.0
    assert tgt.initial_state()[0] == zeta0[0]


# --- TimeFunction ----------------------------------------------------------------------------


def test_time_function_from_number_string_callable():
    num = TimeFunction(2)
    assert num(10.0) == 2.0 and isinstance(num(10.0), float) and num.is_constant
    text = TimeFunction("0.5*sin(t)")
    assert text(np.pi / 2) == pytest.approx(0.5) and not text.is_constant
    assert TimeFunction("2*pi").is_constant
    assert TimeFunction("2*pi")(1.0) == pytest.approx(2 * np.pi)
    func = TimeFunction(lambda t: t**2)
    assert func(3.0) == 9.0 and not func.is_constant
    formula = TimeFunction(Formula("t + 1", ["t"]))
    assert formula(2.0) == 3.0
    assert TimeFunction(np.float64(1.5))(0.0) == 1.5


# --- bad inputs --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Unicycle([0.0, 0.0, 0.0], 0.0, 1.0, 0.0), "position must be 2 finite numbers"),
        (lambda: Unicycle([0.0, np.nan], 0.0, 1.0, 0.0), "position must be 2 finite numbers"),
        (lambda: Unicycle([0.0, 0.0], np.inf, 1.0, 0.0), "heading must be finite"),
        (lambda: Unicycle([0.0, 0.0], 0.0, [1.0, 2.0], 0.0), "speed must be a number"),
        (lambda: Unicycle([0.0, 0.0], 0.0, 1.0, True), "turn_rate must be a number"),
        (lambda: Unicycle([0.0, 0.0], 0.0, np.nan, 0.0), "speed must be finite"),
        (lambda: Aircraft([0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]),
         "position must be 3 finite numbers"),
        (lambda: Aircraft([0, 0, 0], [0, 0], [1, 0, 0], [0, 0, 0]),
         "attitude must be 3 finite numbers"),
        (lambda: Aircraft([0, 0, 0], [0, 0, 0], "1", [0, 0, 0]), "body_velocity must be a list"),
        (lambda: Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0]),
         "body_rates must have 3 entries, got 2"),
        (lambda: Aircraft([0, 0, 0], [0, 0, 0], [1, None, 0], [0, 0, 0]),
         r"body_velocity\[1\] must be a number"),
        (lambda: Static([0.0]), "position must be 2 or 3 finite numbers"),
        (lambda: Static([0.0, 0.0, 0.0], 0.5), "attitude must be 3 finite numbers"),
        (lambda: Prescribed("t"), "needs 3 formulas"),
        (lambda: Prescribed(["t", "t", "t", "t"]), "needs 3 formulas"),
        (lambda: TimeFunction(Formula("x*t", ["x", "t"]), "speed"),
         "speed must be a formula in t only"),
        (lambda: TimeFunction(None, "gain"), "gain must be a number, a formula in t or a callable"),
    ],
)
def test_bad_inputs_raise_transform_error(make, message):
    with pytest.raises(TransformError, match=message):
        make()


def test_formula_in_other_variable_is_refused():
    with pytest.raises(CoopGVFError, match="unknown symbol 'x'"):
        Unicycle([0.0, 0.0], 0.0, "x + 1", 0.0)


@settings(max_examples=40, deadline=None, database=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3.2, 3.2), st.floats(0, 2),
       st.floats(-1, 1), st.sampled_from(["formula", "number", "callable"]),
       st.integers(0, 40), st.sampled_from([0.01, 0.05, 0.3]))
def test_unicycle_closed_form_rk4_equals_stepping(x, y, psi, v, w, kind, n, h):
    """The unicycle's RK4 over all steps at once equals stepping derivative() (the base
    class's loop), stage by stage."""
    from coopgvf.engine.target_trajectory import stepped_rk4, target_rk4

    if kind == "formula":
        speed, turn = f"{v!r} + 0.3*sin(t)", f"{w!r}*cos(2*t)"
    elif kind == "number":
        speed, turn = v, w
    else:
        speed, turn = (lambda t: v * (1 + t)), (lambda t: w - 0.1 * t)
    tgt = Unicycle([x, y], psi, speed, turn)
    fast = target_rk4(tgt, h, n)
    slow = stepped_rk4(tgt, h, n)
    assert fast.error is None and slow.error is None
    for name in ("zs", "ks", "states"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-13,
                                   atol=1e-13, err_msg=name)


def test_unicycle_rk4_with_undefined_inputs_gives_nan_states():
    """sqrt(1 - t) is nan after t = 1: the states become nan there, and the run (which
    checks the target's states) stops with "the target's state became non-finite"."""
    from coopgvf.engine.target_trajectory import target_rk4

    tgt = Unicycle([0, 0], 0.0, "1", "sqrt(1 - t)")
    with np.errstate(invalid="ignore"):
        run = target_rk4(tgt, 0.1, 20)
    assert run.error is None and np.isnan(run.states[-1, 2]) and np.isfinite(run.states[10, 2])


@settings(max_examples=30, deadline=None, database=None)
@given(st.integers(0, 2**31), st.sampled_from(["formula", "number", "callable"]),
       st.integers(0, 30), st.sampled_from([0.01, 0.1, 0.4]))
def test_aircraft_rk4_equals_stepping(seed, kind, n, h):
    """The aircraft's RK4 (attitude stepped, position summed) equals stepping derivative()."""
    from coopgvf.engine.target_trajectory import stepped_rk4, target_rk4

    rng = np.random.default_rng(seed)
    u, p = rng.uniform(-1, 1, 3).tolist(), rng.uniform(-0.5, 0.5, 3).tolist()
    if kind == "formula":
        uvw = [f"{u[0]!r} + 0.2*sin(t)", f"{u[1]!r}*cos(t)", repr(u[2])]
        pqr = [f"{p[0]!r}*sin(2*t)", repr(p[1]), f"{p[2]!r} + 0.1*t"]
    elif kind == "number":
        uvw, pqr = u, p
    else:
        uvw = [lambda t, a=a: a * (1 + t) for a in u]
        pqr = [lambda t, a=a: a - 0.05 * t for a in p]
    tgt = Aircraft(rng.uniform(-2, 2, 3), rng.uniform(-0.8, 0.8, 3), uvw, pqr)
    fast = target_rk4(tgt, h, n)
    slow = stepped_rk4(tgt, h, n)
    assert (fast.error is None) == (slow.error is None)
    assert fast.zs.shape == slow.zs.shape and fast.states.shape == slow.states.shape
    for name in ("zs", "ks", "states"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-12,
                                   atol=1e-12, err_msg=name)


def test_aircraft_rk4_stops_at_the_pitch_singularity_like_stepping():
    from coopgvf.engine.target_trajectory import stepped_rk4, target_rk4

    tgt = Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0])  # pitches up at 1 rad/s
    fast, slow = target_rk4(tgt, 0.01, 300), stepped_rk4(tgt, 0.01, 300)
    assert isinstance(fast.error, AttitudeSingularityError)
    assert str(fast.error) == str(slow.error) and len(fast.zs) == len(slow.zs) < 300
    np.testing.assert_allclose(fast.states, slow.states, atol=1e-12)


def test_a_subclass_with_its_own_derivative_is_stepped_not_given_the_closed_form():
    """The closed forms hold for the unicycle's own ODE only: a subclass that changes the
    derivative is stepped (its trajectory follows its ODE)."""
    from coopgvf.engine.target_trajectory import stepped_rk4, target_rk4

    class Faster(Unicycle):
        def derivative(self, t, zeta):
            return 2.0 * super().derivative(t, zeta)

    tgt = Faster([0.0, 0.0], 0.0, 1.0, 0.0)
    run = target_rk4(tgt, 0.1, 10)
    np.testing.assert_array_equal(run.states, stepped_rk4(tgt, 0.1, 10).states)
    assert run.states[-1, 0] == pytest.approx(2.0)
