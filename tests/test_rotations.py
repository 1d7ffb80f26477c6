"""Tests of the rotation helpers (docs/theory.md sections 4 and 7, item 4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from coopgvf.errors import AttitudeSingularityError, TransformError
from coopgvf.model.rotations import (
    PITCH_MARGIN,
    body_rates_from_euler_rates,
    body_to_inertial_zyx,
    euler_rates_zyx,
    rotation_2d,
    skew,
)

SETTINGS = settings(max_examples=80, deadline=None, database=None)
angle = st.floats(-2 * np.pi, 2 * np.pi, allow_nan=False, allow_infinity=False)
pitch_ok = st.floats(-1.45, 1.45, allow_nan=False, allow_infinity=False)
rate = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(rate, rate, rate).map(np.array)


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def hand_skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


# --- body_to_inertial_zyx --------------------------------------------------------------------


@given(roll=angle, pitch=angle, yaw=angle)
@SETTINGS
def test_zyx_is_orthonormal_with_det_one(roll, pitch, yaw):
    c = body_to_inertial_zyx([roll, pitch, yaw])
    assert c.shape == (3, 3)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(c.T @ c, np.eye(3), atol=1e-12)
    assert np.linalg.det(c) == pytest.approx(1.0, abs=1e-12)


@given(roll=angle, pitch=angle, yaw=angle)
@SETTINGS
def test_zyx_equals_rz_ry_rx_by_hand(roll, pitch, yaw):
    want = rz(yaw) @ ry(pitch) @ rx(roll)
    np.testing.assert_allclose(body_to_inertial_zyx([roll, pitch, yaw]), want, atol=1e-12)


def test_zyx_known_axes():
    # yaw 90 deg: body x -> inertial y
    np.testing.assert_allclose(
        body_to_inertial_zyx([0.0, 0.0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )
    # pitch +90 deg about y: body x -> inertial -z
    np.testing.assert_allclose(
        body_to_inertial_zyx([0.0, np.pi / 2, 0.0]) @ [1, 0, 0], [0, 0, -1], atol=1e-15
    )
    # roll 90 deg: body y -> inertial z
    np.testing.assert_allclose(
        body_to_inertial_zyx([np.pi / 2, 0.0, 0.0]) @ [0, 1, 0], [0, 0, 1], atol=1e-15
    )
    # the order matters: not Rx Ry Rz
    att = [0.3, -0.4, 1.1]
    assert not np.allclose(body_to_inertial_zyx(att), rx(0.3) @ ry(-0.4) @ rz(1.1), atol=1e-3)


def test_zyx_vectorised():
    rng = np.random.default_rng(1)
    att = rng.uniform(-3, 3, size=(4, 5, 3))
    c = body_to_inertial_zyx(att)
    assert c.shape == (4, 5, 3, 3)
    for i in range(4):
        for j in range(5):
            np.testing.assert_allclose(c[i, j], body_to_inertial_zyx(att[i, j]), atol=1e-14)


# --- rotation_2d -------------------------------------------------------------------------------


@given(psi=angle)
@SETTINGS
def test_rotation_2d(psi):
    r = rotation_2d(psi)
    want = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    np.testing.assert_allclose(r, want, atol=1e-14)
    np.testing.assert_allclose(r, Rotation.from_euler("z", psi).as_matrix()[:2, :2], atol=1e-12)
    np.testing.assert_allclose(r @ r.T, np.eye(2), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
    # the planar rotation is the upper block of a pure yaw
    np.testing.assert_allclose(r, body_to_inertial_zyx([0.0, 0.0, psi])[:2, :2], atol=1e-12)


def test_rotation_2d_vectorised():
    psi = np.linspace(-4, 4, 6).reshape(2, 3)
    r = rotation_2d(psi)
    assert r.shape == (2, 3, 2, 2)
    np.testing.assert_allclose(r[1, 2], rotation_2d(psi[1, 2]), atol=1e-15)


# --- skew ----------------------------------------------------------------------------------------


@given(w=vec3, v=vec3)
@SETTINGS
def test_skew_is_cross_product(w, v):
    s = skew(w)
    np.testing.assert_allclose(s @ v, np.cross(w, v), atol=1e-12)
    np.testing.assert_allclose(s, -s.T, atol=0)
    np.testing.assert_allclose(s, hand_skew(w), atol=0)


def test_skew_vectorised():
    w = np.arange(12.0).reshape(4, 3)
    s = skew(w)
    assert s.shape == (4, 3, 3)
    for i in range(4):
        np.testing.assert_array_equal(s[i], hand_skew(w[i]))


# --- Euler-rate kinematics -------------------------------------------------------------------


def hand_euler_rates(att, w):
    roll, pitch, _ = att
    p, q, r = w
    return np.array(
        [
            p + np.tan(pitch) * (q * np.sin(roll) + r * np.cos(roll)),
            q * np.cos(roll) - r * np.sin(roll),
            (q * np.sin(roll) + r * np.cos(roll)) / np.cos(pitch),
        ]
    )


@given(roll=angle, pitch=pitch_ok, yaw=angle, w=vec3)
@SETTINGS
def test_euler_rates_standard_formula(roll, pitch, yaw, w):
    att = np.array([roll, pitch, yaw])
    np.testing.assert_allclose(euler_rates_zyx(att, w), hand_euler_rates(att, w), atol=1e-10)


@given(roll=angle, pitch=pitch_ok, yaw=angle, w=vec3)
@SETTINGS
def test_euler_rates_give_body_rate_kinematics(roll, pitch, yaw, w):
    """With att_dot = euler_rates_zyx(att, w): dC/dt = C [w]x and d(C^T)/dt = -[w]x C^T."""
    att = np.array([roll, pitch, yaw])
    att_dot = euler_rates_zyx(att, w)
    h = 1e-6
    c = body_to_inertial_zyx(att)
    dc = (body_to_inertial_zyx(att + h * att_dot) - body_to_inertial_zyx(att - h * att_dot)) / (
        2 * h
    )
    tol = 1e-7 * (1 + np.max(np.abs(att_dot)))
    np.testing.assert_allclose(dc, c @ hand_skew(w), atol=tol)
    np.testing.assert_allclose(dc.T, -hand_skew(w) @ c.T, atol=tol)


@given(roll=angle, pitch=pitch_ok, yaw=angle, w=vec3)
@SETTINGS
def test_body_rates_invert_euler_rates(roll, pitch, yaw, w):
    att = np.array([roll, pitch, yaw])
    rates = euler_rates_zyx(att, w)
    np.testing.assert_allclose(body_rates_from_euler_rates(att, rates), w, atol=1e-9)
    # and the other way round
    np.testing.assert_allclose(
        euler_rates_zyx(att, body_rates_from_euler_rates(att, w)), w,
        atol=1e-9 * (1 + 1 / np.cos(pitch) ** 2),
    )


@given(roll=angle, pitch=angle, yaw=angle, rates=vec3)
@SETTINGS
def test_body_rates_from_euler_rates_kinematics(roll, pitch, yaw, rates):
    """For any Euler rates (even at gimbal lock): dC/dt = C [w]x with w the returned body rates."""
    att = np.array([roll, pitch, yaw])
    w = body_rates_from_euler_rates(att, rates)
    h = 1e-6
    dc = (body_to_inertial_zyx(att + h * rates) - body_to_inertial_zyx(att - h * rates)) / (2 * h)
    np.testing.assert_allclose(dc, body_to_inertial_zyx(att) @ hand_skew(w), atol=1e-7)


def test_euler_rates_integrate_to_constant_body_rate_rotation():
    """Integrating the Euler rates for constant body rates gives C(t) = C0 expm(t [w]x)."""
    from scipy.integrate import solve_ivp
    from scipy.linalg import expm

    att0 = np.array([0.2, -0.3, 0.7])
    w = np.array([0.3, -0.2, 0.5])
    sol = solve_ivp(lambda t, a: euler_rates_zyx(a, w), (0, 2.0), att0, rtol=1e-11, atol=1e-12)
    want = body_to_inertial_zyx(att0) @ expm(2.0 * hand_skew(w))
    np.testing.assert_allclose(body_to_inertial_zyx(sol.y[:, -1]), want, atol=1e-8)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-4, -np.pi / 2 + 5e-4,
                                   np.pi / 2 + 2 * np.pi])
def test_attitude_singularity_near_gimbal_lock(pitch):
    with pytest.raises(AttitudeSingularityError, match="pitch") as info:
        euler_rates_zyx([0.1, pitch, 0.2], [0.0, 0.1, 0.1])
    assert "pi/2" in str(info.value)
    assert isinstance(info.value, TransformError)


def test_no_singularity_just_outside_margin():
    pitch = np.pi / 2 - 3 * PITCH_MARGIN
    out = euler_rates_zyx([0.1, pitch, 0.2], [0.0, 0.1, 0.1])
    assert np.all(np.isfinite(out))
    # the inverse map is defined everywhere, also at gimbal lock
    assert np.all(np.isfinite(body_rates_from_euler_rates([0.0, np.pi / 2, 0.0], [1.0, 1.0, 1.0])))


def test_body_rates_of_a_batch_equal_one_by_one():
    rng = np.random.default_rng(2)
    att, rates = rng.uniform(-1.2, 1.2, (5, 4, 3)), rng.normal(size=(5, 4, 3))
    batch = body_rates_from_euler_rates(att, rates)
    assert batch.shape == (5, 4, 3)
    for i in range(5):
        for j in range(4):
            np.testing.assert_array_equal(batch[i, j], body_rates_from_euler_rates(att[i, j],
                                                                                   rates[i, j]))
