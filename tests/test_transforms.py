"""Tests of the transformations ``P X = F(I X, zeta, t)`` (docs/theory.md section 4).

The central property: the inertial command ``u = to_inertial(x, zeta, zetadot, v_p, t)`` must
make the robot's position in the moving frame change at the velocity ``v_p``, i.e.
``d/dt F(x + t u, zeta + t zetadot, t) = v_p``, checked here by finite differences for every
kind of transformation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import hand_skew, rot_zyx
from coopgvf.errors import CoopGVFError, SingularJacobianError, TransformError
from coopgvf.model.field import GuidingField, inertial_command
from coopgvf.model.paths import Ellipse, Lissajous
from coopgvf.model.rotations import euler_rates_zyx
from coopgvf.model.transforms import (
    AbstractTransform,
    CallableTransform,
    ExpressionTransform,
    Rigid2D,
    Rigid3D,
)

SETTINGS = settings(max_examples=50, deadline=None, database=None)
coord = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
ang = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
speed = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
time = st.floats(0.0, 10.0, allow_nan=False, allow_infinity=False)
gain = st.floats(0.2, 4.0, allow_nan=False, allow_infinity=False)


def vec(elem, n):
    return st.lists(elem, min_size=n, max_size=n).map(np.array)


def rot2(psi):
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


# --- the transformations under test ----------------------------------------------------------

SCALED_RIGID = [
    "((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / (1 + 0.2*sin(t))",
    "(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / (1 + 0.2*sin(t))",
]


def _scale(t):
    return 1.0 + 0.2 * np.sin(t)


def _scaled_forward(x, z, t):
    return ((x - z[:2]) @ rot2(z[2])) / _scale(t)


def _scaled_jacobian(x, z, t):
    return np.broadcast_to(rot2(z[2]).T / _scale(t), x.shape[:-1] + (2, 2))


def _scaled_dzeta(x, z, t):
    rt = rot2(z[2]).T
    d = x - z[:2]
    drt = np.array([[-np.sin(z[2]), np.cos(z[2])], [-np.cos(z[2]), -np.sin(z[2])]])
    out = np.zeros(x.shape[:-1] + (2, 3))
    out[..., :, :2] = -rt / _scale(t)
    out[..., :, 2] = d @ drt.T / _scale(t)
    return out


def _scaled_dt(x, z, t):
    return -0.2 * np.cos(t) / _scale(t) * _scaled_forward(x, z, t)


def _scaled_inverse(xp, z, t):
    return _scale(t) * xp @ rot2(z[2]).T + z[:2]


NONLINEAR_3D = [
    "x - a*cos(t) + 0.1*sin(y)",
    "y - b + 0.1*sin(z + t)",
    "(1 + 0.1*sin(t))*z + 0.1*sin(x)",
]


@dataclass
class Case:
    transform: AbstractTransform
    dim: int
    zeta_size: int
    # which zeta entries are angles (drawn from [-pi, pi]); the others are coordinates
    angles: tuple[int, ...] = ()


@cache
def cases() -> dict[str, Case]:
    return {
        "rigid2d": Case(Rigid2D(), 2, 3, (2,)),
        "rigid3d": Case(Rigid3D(), 3, 6, (3, 4, 5)),
        "callable_analytic": Case(
            CallableTransform(
                _scaled_forward,
                2,
                ("x_d", "y_d", "psi"),
                jacobian=_scaled_jacobian,
                dzeta=_scaled_dzeta,
                dt=_scaled_dt,
                inverse=_scaled_inverse,
            ),
            2,
            3,
            (2,),
        ),
        "callable_fd": Case(CallableTransform(_scaled_forward, 2, ("x_d", "y_d", "psi")), 2, 3,
                            (2,)),
        "expression_scaled": Case(ExpressionTransform(SCALED_RIGID, ["x_d", "y_d", "psi"]), 2, 3,
                                  (2,)),
        "expression_3d": Case(ExpressionTransform(NONLINEAR_3D, ["a", "b"]), 3, 2),
        "callable_no_zeta": Case(
            CallableTransform(lambda x, z, t: x / (1 + 0.5 * np.sin(t) ** 2), 2), 2, 0
        ),
    }


CASE_IDS = [
    "rigid2d",
    "rigid3d",
    "callable_analytic",
    "callable_fd",
    "expression_scaled",
    "expression_3d",
    "callable_no_zeta",
]


@st.composite
def states(draw, case_id):
    case = cases()[case_id]
    n, m = case.dim, case.zeta_size
    zeta = np.array([draw(ang) if k in case.angles else draw(coord) for k in range(m)])
    return {
        "x": draw(vec(coord, n)),
        "zeta": zeta,
        "zetadot": draw(vec(speed, m)),
        "v_p": draw(vec(speed, n)),
        "t": draw(time),
    }


def fd_jacobian(tf, x, zeta, t, h=1e-6):
    cols = []
    for k in range(len(x)):
        e = np.zeros(len(x))
        e[k] = h
        cols.append((tf.forward(x + e, zeta, t) - tf.forward(x - e, zeta, t)) / (2 * h))
    return np.stack(cols, -1)


def per_case(test):
    """Run a hypothesis test body for every case."""

    @pytest.mark.parametrize("case_id", CASE_IDS)
    def wrapper(case_id):
        @given(s=states(case_id))
        @SETTINGS
        def inner(s):
            test(cases()[case_id].transform, **s)

        inner()

    wrapper.__name__ = test.__name__
    wrapper.__doc__ = test.__doc__
    return wrapper


# --- generic properties over every transformation ----------------------------------------------


@per_case
def test_round_trip(tf, x, zeta, zetadot, v_p, t):
    xp = tf.forward(x, zeta, t)
    np.testing.assert_allclose(tf.inverse(xp, zeta, t), x, atol=1e-9)
    np.testing.assert_allclose(tf.forward(tf.inverse(x, zeta, t), zeta, t), x, atol=1e-9)


@per_case
def test_jacobian_matches_finite_differences(tf, x, zeta, zetadot, v_p, t):
    jac = tf.jacobian(x, zeta, t)
    assert jac.shape == (len(x), len(x))
    np.testing.assert_allclose(jac, fd_jacobian(tf, x, zeta, t), atol=1e-7)


@per_case
def test_feedforward_matches_finite_differences(tf, x, zeta, zetadot, v_p, t):
    """feedforward = d/dh F(x, zeta + h zetadot, t + h) at h = 0 (robot at rest)."""
    h = 1e-6
    fd = (tf.forward(x, zeta + h * zetadot, t + h) - tf.forward(x, zeta - h * zetadot, t - h)) / (
        2 * h
    )
    np.testing.assert_allclose(tf.feedforward(x, zeta, zetadot, t), fd, atol=1e-7)


@per_case
def test_to_inertial_gives_the_requested_moving_frame_velocity(tf, x, zeta, zetadot, v_p, t):
    """The key property: d/dh F(x + h u, zeta + h zetadot, t + h) = v_p."""
    u = tf.to_inertial(x, zeta, zetadot, v_p, t)
    h = 1e-6
    fd = (
        tf.forward(x + h * u, zeta + h * zetadot, t + h)
        - tf.forward(x - h * u, zeta - h * zetadot, t - h)
    ) / (2 * h)
    np.testing.assert_allclose(fd, v_p, atol=1e-7 * (1 + np.max(np.abs(u))))
    # and it is J^-1 (v_p - feedforward)
    jac = tf.jacobian(x, zeta, t)
    np.testing.assert_allclose(jac @ u, v_p - tf.feedforward(x, zeta, zetadot, t), atol=1e-9)


@pytest.mark.parametrize("case_id", CASE_IDS)
def test_vectorised_equals_one_by_one(case_id):
    case = cases()[case_id]
    tf, n, m = case.transform, case.dim, case.zeta_size
    rng = np.random.default_rng(7)
    x = rng.uniform(-3, 3, size=(5, n))
    zeta = rng.uniform(-1, 1, size=m)
    zetadot = rng.uniform(-1, 1, size=m)
    v_p = rng.uniform(-1, 1, size=(5, n))
    t = 1.3
    many = {
        "forward": tf.forward(x, zeta, t),
        "inverse": tf.inverse(x, zeta, t),
        "jacobian": tf.jacobian(x, zeta, t),
        "feedforward": tf.feedforward(x, zeta, zetadot, t),
        "to_inertial": tf.to_inertial(x, zeta, zetadot, v_p, t),
    }
    assert many["forward"].shape == (5, n)
    assert many["jacobian"].shape == (5, n, n)
    assert many["to_inertial"].shape == (5, n)
    for i in range(5):
        np.testing.assert_allclose(many["forward"][i], tf.forward(x[i], zeta, t), atol=1e-12)
        np.testing.assert_allclose(many["inverse"][i], tf.inverse(x[i], zeta, t), atol=1e-10)
        np.testing.assert_allclose(many["jacobian"][i], tf.jacobian(x[i], zeta, t), atol=1e-9)
        np.testing.assert_allclose(
            many["feedforward"][i], tf.feedforward(x[i], zeta, zetadot, t), atol=1e-8
        )
        np.testing.assert_allclose(
            many["to_inertial"][i], tf.to_inertial(x[i], zeta, zetadot, v_p[i], t), atol=1e-8
        )


# --- specific transformations ------------------------------------------------------------------


@given(x=vec(coord, 2), zeta=st.tuples(coord, coord, ang).map(np.array), t=time)
@SETTINGS
def test_rigid2d_closed_form_and_orthogonal_jacobian(x, zeta, t):
    tf = Rigid2D()
    r = rot2(zeta[2])
    np.testing.assert_allclose(tf.forward(x, zeta, t), r.T @ (x - zeta[:2]), atol=1e-12)
    jac = tf.jacobian(x, zeta, t)
    np.testing.assert_allclose(jac, r.T, atol=1e-14)
    np.testing.assert_allclose(jac @ jac.T, np.eye(2), atol=1e-14)
    assert np.linalg.det(jac) == pytest.approx(1.0)


@given(x=vec(coord, 3), pos=vec(coord, 3), att=vec(ang, 3), t=time)
@SETTINGS
def test_rigid3d_closed_form_and_orthogonal_jacobian(x, pos, att, t):
    tf = Rigid3D()
    zeta = np.concatenate([pos, att])
    c = rot_zyx(att)
    np.testing.assert_allclose(tf.rotation(zeta), c, atol=1e-12)
    np.testing.assert_allclose(tf.forward(x, zeta, t), c.T @ (x - pos), atol=1e-12)
    jac = tf.jacobian(x, zeta, t)
    np.testing.assert_allclose(jac, c.T, atol=1e-12)
    np.testing.assert_allclose(jac @ jac.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(jac) == pytest.approx(1.0)


@given(
    x=vec(coord, 3),
    pos=vec(coord, 3),
    att=st.tuples(ang, st.floats(-1.4, 1.4), ang).map(np.array),
    vel=vec(speed, 3),
    w=vec(speed, 3),
)
@SETTINGS
def test_rigid3d_feedforward_uses_body_rates(x, pos, att, vel, w):
    """feedforward = -C^T Xdot_d - w x P X, with d(C^T)/dt = -[w]x C^T."""
    tf = Rigid3D()
    zeta = np.concatenate([pos, att])
    zetadot = np.concatenate([vel, euler_rates_zyx(att, w)])
    np.testing.assert_allclose(tf.body_rates(zeta, zetadot), w, atol=1e-9)
    c = rot_zyx(att)
    xp = c.T @ (x - pos)
    want = -c.T @ vel - hand_skew(w) @ xp
    np.testing.assert_allclose(tf.feedforward(x, zeta, zetadot), want, atol=1e-8)


@given(s=states("expression_scaled"))
@SETTINGS
def test_expression_transform_equals_closed_forms(s):
    """The symbolic derivatives of the scaled rigid motion equal the hand-written ones."""
    tf = cases()["expression_scaled"].transform
    x, z, zd, t = s["x"], s["zeta"], s["zetadot"], s["t"]
    np.testing.assert_allclose(tf.forward(x, z, t), _scaled_forward(x, z, t), atol=1e-12)
    np.testing.assert_allclose(tf.jacobian(x, z, t), _scaled_jacobian(x, z, t), atol=1e-12)
    want_ff = _scaled_dzeta(x, z, t) @ zd + _scaled_dt(x, z, t)
    np.testing.assert_allclose(tf.feedforward(x, z, zd, t), want_ff, atol=1e-11)
    np.testing.assert_allclose(tf.inverse(_scaled_forward(x, z, t), z, t), x, atol=1e-9)


@given(s=states("rigid2d"))
@SETTINGS
def test_expression_rigid_motion_equals_rigid2d(s):
    tf = expression_rigid()
    ref = Rigid2D()
    x, z, zd, v, t = s["x"], s["zeta"], s["zetadot"], s["v_p"], s["t"]
    np.testing.assert_allclose(tf.forward(x, z, t), ref.forward(x, z, t), atol=1e-12)
    np.testing.assert_allclose(tf.feedforward(x, z, zd, t), ref.feedforward(x, z, zd, t),
                               atol=1e-11)
    np.testing.assert_allclose(tf.to_inertial(x, z, zd, v, t), ref.to_inertial(x, z, zd, v, t),
                               atol=1e-10)


@cache
def expression_rigid():
    return ExpressionTransform(
        ["(x - x_d)*cos(psi) + (y - y_d)*sin(psi)", "-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)"],
        ["x_d", "y_d", "psi"],
    )


def test_transform_metadata():
    assert Rigid2D().zeta_names == ("x_d", "y_d", "psi")
    assert Rigid3D().zeta_names == ("x_d", "y_d", "z_d", "roll", "pitch", "yaw")
    tf = cases()["expression_scaled"].transform
    assert (tf.dim, tf.zeta_size, tf.zeta_names) == (2, 3, ("x_d", "y_d", "psi"))
    assert tf.texts == tuple(SCALED_RIGID)


# --- the paper's control law (5-2) and its 3-D counterpart -------------------------------------


@given(
    x=vec(coord, 2),
    theta=st.floats(-10, 10),
    zeta=st.tuples(coord, coord, ang).map(np.array),
    zetadot=vec(speed, 3),
    k=vec(gain, 2),
)
@SETTINGS
def test_rigid2d_command_is_paper_law_5_2(x, theta, zeta, zetadot, k):
    """u = Xdot_d - R(psi) S(omega) P X + R(psi) chi_x, S(w) = [[0, w], [-w, 0]]."""
    field = GuidingField(Ellipse(2.0, 1.0), k=k)
    u, thetadot = inertial_command(field, Rigid2D(), x, theta, zeta, zetadot)
    r = rot2(zeta[2])
    omega = zetadot[2]
    s_mat = np.array([[0.0, omega], [-omega, 0.0]])
    px = r.T @ (x - zeta[:2])
    f = np.array([2 * np.cos(theta), np.sin(theta)])
    fp = np.array([-2 * np.sin(theta), np.cos(theta)])
    phi = px - f
    chi_x = fp - k * phi  # s = (-1)^2 = +1, G = I
    want = zetadot[:2] - r @ s_mat @ px + r @ chi_x
    np.testing.assert_allclose(u, want, atol=1e-11)
    assert float(thetadot) == pytest.approx(1.0 + np.sum(k * phi * fp), abs=1e-11)


@given(
    x=vec(coord, 3),
    theta=st.floats(-10, 10),
    pos=vec(coord, 3),
    att=st.tuples(ang, st.floats(-1.4, 1.4), ang).map(np.array),
    vel=vec(speed, 3),
    w=vec(speed, 3),
)
@SETTINGS
def test_rigid3d_command_is_section_4_law(x, theta, pos, att, vel, w):
    """I Xdot = Xdot_d + C [w]x P X + C chi_x (docs/theory.md section 4), paper's 3-D path."""
    field = GuidingField(Lissajous.paper_3d())
    zeta = np.concatenate([pos, att])
    zetadot = np.concatenate([vel, euler_rates_zyx(att, w)])
    u, thetadot = inertial_command(field, Rigid3D(), x, theta, zeta, zetadot)
    c = rot_zyx(att)
    px = c.T @ (x - pos)
    f = np.array([2 * np.cos(theta), np.sin(theta), np.cos(theta / 2)])
    fp = np.array([-2 * np.sin(theta), np.cos(theta), -0.5 * np.sin(theta / 2)])
    phi = px - f
    chi_x = -fp - phi  # s = (-1)^3 = -1
    want = vel + c @ hand_skew(w) @ px + c @ chi_x
    np.testing.assert_allclose(u, want, atol=1e-8)
    assert float(thetadot) == pytest.approx(-1.0 + np.sum(phi * fp), abs=1e-11)


# --- singular Jacobians ------------------------------------------------------------------------


def test_singular_expression_transform_at_t0():
    tf = ExpressionTransform(["x*t", "y"])
    with pytest.raises(SingularJacobianError, match=r"t = 0 s") as info:
        tf.to_inertial([1.0, 2.0], [], [], [1.0, 0.0], 0.0)
    assert "condition number" in str(info.value)
    assert isinstance(info.value, TransformError)
    # away from t = 0 it is invertible and the command is exact
    u = tf.to_inertial([1.0, 2.0], [], [], [1.0, 0.5], 2.0)
    # P Xdot = (x t)' = u_x t + x, y' = u_y
    np.testing.assert_allclose([u[0] * 2.0 + 1.0, u[1]], [1.0, 0.5], atol=1e-12)


def test_badly_conditioned_but_nonzero_jacobian_is_refused():
    tf = ExpressionTransform(["x*t", "y"])
    with pytest.raises(SingularJacobianError, match=r"condition number 1e\+09 > 1e\+08"):
        tf.to_inertial([1.0, 2.0], [], [], [1.0, 0.0], 1e-9)


def test_singular_jacobian_names_the_point():
    tf = ExpressionTransform(["x*y", "y"])  # J = [[y, x], [0, 1]], singular where y = 0
    x = np.array([[1.0, 1.0], [1.0, 0.0], [2.0, 1.0]])
    with pytest.raises(SingularJacobianError, match="point 2"):
        tf.to_inertial(x, [], [], np.zeros((3, 2)), 0.5)


@pytest.mark.parametrize("analytic", [False, True])
def test_callable_transform_collapsing_a_dimension(analytic):
    def fwd(x, z, t):
        s = x[..., 0] + x[..., 1]
        return np.stack([s, 2 * s], -1)

    def jac(x, z, t):
        return np.broadcast_to(np.array([[1.0, 1.0], [2.0, 2.0]]), x.shape[:-1] + (2, 2))

    tf = CallableTransform(fwd, 2, jacobian=jac if analytic else None)
    with pytest.raises(SingularJacobianError, match=r"t = 2\.5 s") as info:
        tf.to_inertial([1.0, 2.0], [], [], [0.0, 0.0], 2.5)
    assert "condition number" in str(info.value)
    with pytest.raises(SingularJacobianError, match="condition number"):
        tf.inverse([1.0, 0.0], [], 2.5)


def test_max_condition_is_respected():
    def fwd(x, z, t):
        return x * np.array([1.0, 1e-5])

    with pytest.raises(SingularJacobianError):
        CallableTransform(fwd, 2, max_condition=1e4).to_inertial([1.0, 1.0], [], [], [1.0, 1.0])
    u = CallableTransform(fwd, 2).to_inertial([1.0, 1.0], [], [], [1.0, 1e-5])
    np.testing.assert_allclose(u, [1.0, 1.0], rtol=1e-6)


def test_newton_inverse_failure_is_reported():
    tf = cases()["expression_3d"].transform
    with pytest.raises(TransformError, match="did not converge in 1 iterations"):
        tf.inverse([3.0, -2.0, 1.0], [0.5, 0.1], 0.3, max_iter=1)


# --- invalid inputs ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: Rigid2D().forward([0.0, 0.0], [0.0, 0.0]),
         r"Rigid2D expects a state zeta of shape \(3,\)"),
        (lambda: Rigid2D().feedforward([0.0, 0.0], [0.0, 0.0, 0.0], [1.0]),
         r"Rigid2D expects a state zeta of shape \(3,\), got \(1,\)"),
        (lambda: Rigid3D().forward([0.0, 0.0, 0.0], [0.0] * 3),
         r"Rigid3D expects a state zeta of shape \(6,\)"),
        (lambda: ExpressionTransform(["x"]), "needs 2 or 3 formulas, got 1"),
        (lambda: ExpressionTransform(["x", "y"], ["x"]), r"state names \['x'\] clash"),
        (lambda: ExpressionTransform(["x", "y"], ["t"]), r"state names \['t'\] clash"),
        (lambda: CallableTransform(lambda x, z, t: x, 0), "dim must be >= 1, got 0"),
    ],
)
def test_invalid_inputs_raise_transform_error(call, message):
    with pytest.raises(TransformError, match=message):
        call()


def test_expression_transform_unknown_symbol():
    with pytest.raises(CoopGVFError, match="unknown symbol 'q'"):
        ExpressionTransform(["x + q", "y"])


@pytest.mark.parametrize("frame", ["2d", "3d", "expression"])
def test_forward_series_equals_forward_at_each_time(frame):
    from coopgvf import ExpressionTransform, Rigid2D, Rigid3D

    rng = np.random.default_rng(5)
    n_t, n = 7, 4
    if frame == "2d":
        tf, size, dim = Rigid2D(), 3, 2
    elif frame == "3d":
        tf, size, dim = Rigid3D(), 6, 3
    else:
        tf = ExpressionTransform(["x*(1 + 0.1*t) + x_d", "y"], zeta_names=["x_d", "y_d", "psi"])
        size, dim = 3, 2
    x = rng.normal(size=(n_t, n, dim))
    zetas = rng.normal(size=(n_t, size))
    ts = np.linspace(0, 3, n_t)
    got = tf.forward_series(x, zetas, ts)
    want = np.stack([tf.forward(x[k], zetas[k], ts[k]) for k in range(n_t)])
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)
