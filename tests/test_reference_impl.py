"""Sanity tests of the independent reference implementation (tests/reference_impl.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_impl as ref

SQ2 = np.sqrt(2.0)


@pytest.fixture(scope="module")
def run2d():
    return ref.paper2d(np.linspace(0.0, 15.0, 1501))


@pytest.fixture(scope="module")
def run3d():
    return ref.paper3d(np.linspace(0.0, 20.0, 2001))


# --- convergence ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["run2d", "run3d"])
def test_converges(name, request):
    out = request.getfixturevalue(name)
    assert np.all(out["path_error"][-1] < 1e-5)
    assert np.all(np.abs(out["coordination_error"][-1]) < 1e-5)
    # path errors below 1e-3 from t = 8 s on
    late = out["t"] >= 8.0
    assert np.all(out["path_error"][late] < 1e-3)
    # the field never vanishes (non-singular)
    assert np.all(out["field_norm"] > 0.5)


def test_shapes(run2d, run3d):
    n_t2 = len(run2d["t"])
    assert run2d["position"].shape == (n_t2, 2, 2)
    assert run2d["position_moving"].shape == (n_t2, 2, 2)
    assert run2d["theta"].shape == (n_t2, 2)
    assert run2d["coordination_error"].shape == (n_t2, 1)
    assert run2d["target_position"].shape == (n_t2, 2)
    assert run2d["target_attitude"].shape == (n_t2,)
    n_t3 = len(run3d["t"])
    assert run3d["position"].shape == (n_t3, 4, 3)
    assert run3d["coordination_error"].shape == (n_t3, 3)
    assert run3d["target_attitude"].shape == (n_t3, 3)
    assert run3d["field_norm"].shape == (n_t3, 4)


# --- 2-D initial values computed by hand ----------------------------------------------------


def test_2d_initial_values(run2d):
    # R(-pi/4) (2, 1) = (3, -1)/sqrt2 ; R(-pi/4) (1, -2) = (-1, -3)/sqrt2
    px1 = np.array([3.0, -1.0]) / SQ2
    px2 = np.array([-1.0, -3.0]) / SQ2
    np.testing.assert_allclose(run2d["position_moving"][0, 0], px1, atol=1e-14)
    np.testing.assert_allclose(run2d["position_moving"][0, 1], px2, atol=1e-14)
    # f(0) = (2, 0), f'(0) = (0, 1)
    phi1 = px1 - np.array([2.0, 0.0])
    phi2 = px2 - np.array([2.0, 0.0])
    np.testing.assert_allclose(
        run2d["path_error"][0], [np.hypot(*phi1), np.hypot(*phi2)], atol=1e-14
    )
    np.testing.assert_allclose(run2d["path_error"][0, 0], np.sqrt((3 / SQ2 - 2) ** 2 + 0.5))
    # s = +1: chi_x = (0, 1) - phi, chi_theta = 1 + phi_y
    for a, phi in enumerate([phi1, phi2]):
        chi = np.array([-phi[0], 1.0 - phi[1], 1.0 + phi[1]])
        np.testing.assert_allclose(run2d["field_norm"][0, a], np.linalg.norm(chi), atol=1e-14)
    np.testing.assert_allclose(run2d["field_norm"][0, 0], 1.7362945, atol=1e-6)
    np.testing.assert_allclose(run2d["coordination_error"][0], [-np.pi / 4.0], atol=1e-15)
    np.testing.assert_allclose(run2d["target_position"][0], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(run2d["target_attitude"][0], np.pi / 4.0, atol=1e-15)
    np.testing.assert_allclose(run2d["position"][0], [[2.0, 1.0], [1.0, -2.0]], atol=1e-15)


def test_3d_initial_values(run3d):
    C0 = ref.body_to_inertial(0.0, 0.0, np.pi / 4.0)
    X0 = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 2.0]])
    # C0^T (X - (0,0,1)); yaw pi/4: (x, y) -> ((x + y)/sqrt2, (y - x)/sqrt2)
    expected = np.array(
        [
            [1 / SQ2, -1 / SQ2, -1.0],
            [SQ2, 0.0, -1.0],
            [-1 / SQ2, 1 / SQ2, -1.0],
            [1 / SQ2, -1 / SQ2, 1.0],
        ]
    )
    np.testing.assert_allclose(run3d["position_moving"][0], expected, atol=1e-14)
    np.testing.assert_allclose((X0 - [0.0, 0.0, 1.0]) @ C0, expected, atol=1e-14)
    f0 = np.array([2.0, 0.0, 1.0])
    np.testing.assert_allclose(
        run3d["path_error"][0], np.linalg.norm(expected - f0, axis=1), atol=1e-14
    )
    np.testing.assert_allclose(run3d["coordination_error"][0], [-np.pi / 6.0] * 3, atol=1e-15)


# --- target motion --------------------------------------------------------------------------


def test_2d_target_closed_form(run2d):
    t = run2d["t"]
    psi = np.pi / 4.0 + 0.5 * (1.0 - np.cos(t))  # integral of omega_d = 0.5 sin t
    np.testing.assert_allclose(run2d["target_attitude"], psi, atol=1e-9)
    for m in [100, 700, 1500]:
        x = quad(lambda s: np.cos(np.pi / 4 + 0.5 * (1 - np.cos(s))), 0.0, t[m], epsabs=1e-13)[0]
        y = quad(lambda s: np.sin(np.pi / 4 + 0.5 * (1 - np.cos(s))), 0.0, t[m], epsabs=1e-13)[0]
        np.testing.assert_allclose(run2d["target_position"][m], [x, y], atol=1e-9)


def test_rotation_matrices_orthonormal():
    rng = np.random.default_rng(0)
    for _ in range(20):
        roll, pitch, yaw = rng.uniform(-1.5, 1.5, 3)
        C = ref.body_to_inertial(roll, pitch, yaw)
        np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(C), 1.0, atol=1e-14)
        R = ref.rot2(yaw)
        np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-14)
    # the explicit entries of the paper's translational kinematics (Z-Y-X)
    r1, r2, r3 = 0.3, -0.2, 0.7
    c1, s1, c2, s2, c3, s3 = np.cos(r1), np.sin(r1), np.cos(r2), np.sin(r2), np.cos(r3), np.sin(r3)
    paper = np.array(
        [
            [c2 * c3, s1 * s2 * c3 - c1 * s3, s1 * s3 + c1 * s2 * c3],
            [c2 * s3, s1 * s2 * s3 + c1 * c3, -(s1 * c3 - c1 * s2 * s3)],
            [-s2, s1 * c2, c1 * c2],
        ]
    )
    np.testing.assert_allclose(ref.body_to_inertial(r1, r2, r3), paper, atol=1e-15)


def test_3d_euler_rates_match_body_rates(run3d):
    """dC/dt = C [omega]x with omega the body rates: checks the Euler-rate equations."""
    h = 1e-4
    for t in [1.3, 5.0, 12.7]:
        out = ref.paper3d(np.array([t - h, t, t + h]))
        Cm, C0, Cp = (ref.body_to_inertial(*out["target_attitude"][k]) for k in range(3))
        dC = (Cp - Cm) / (2 * h)
        p, q, r = ref.body_rates(t)
        skew = np.array([[0.0, -r, q], [r, 0.0, -p], [-q, p, 0.0]])
        np.testing.assert_allclose(dC, C0 @ skew, atol=1e-10)


# --- the inertial command makes d/dt(P X) = chi_x -------------------------------------------


def _check_pdot_is_chi_x(fn, f, fprime, k, times):
    h = 1e-4
    for t in times:
        out = fn(np.array([t - h, t, t + h]))
        px = out["position_moving"]
        dpx = (px[2] - px[0]) / (2 * h)
        for a in range(px.shape[1]):
            chi_x, _ = ref.field_in_P(px[1, a], out["theta"][1, a], f, fprime, k)
            np.testing.assert_allclose(dpx[a], chi_x, atol=1e-6)


@pytest.mark.slow
def test_3d_moving_frame_velocity_is_chi_x():
    _check_pdot_is_chi_x(
        ref.paper3d, ref.lissajous, ref.lissajous_prime, np.ones(3), [0.5, 3.0, 9.0, 17.0]
    )


def test_2d_moving_frame_velocity_is_chi_x():
    _check_pdot_is_chi_x(
        ref.paper2d, ref.ellipse, ref.ellipse_prime, np.ones(2), [0.5, 3.0, 9.0, 14.0]
    )


def test_moving_frame_consistent_with_inertial(run2d, run3d):
    for m in [0, 500, 1500]:
        C = ref.rot2(run2d["target_attitude"][m])
        rel = run2d["position"][m] - run2d["target_position"][m]
        np.testing.assert_allclose(run2d["position_moving"][m], rel @ C, atol=1e-13)
        C3 = ref.body_to_inertial(*run3d["target_attitude"][m])
        rel3 = run3d["position"][m] - run3d["target_position"][m]
        np.testing.assert_allclose(run3d["position_moving"][m], rel3 @ C3, atol=1e-13)


def test_2d_law_matches_paper_5_2():
    """Term-by-term: u = Xdot_d - R S(omega_d) P X + R chi_x (law 5-2; docs/theory.md section 4)."""
    rng = np.random.default_rng(1)
    for _ in range(10):
        t = rng.uniform(0.0, 15.0)
        y = rng.normal(size=9)
        dy = ref.rhs_2d(t, y)
        psi = y[2]
        w = 0.5 * np.sin(t)
        R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
        S = np.array([[0.0, w], [-w, 0.0]])
        xdot_d = np.array([np.cos(psi), np.sin(psi)])
        thetas = [y[5], y[8]]
        c = [-(thetas[0] - thetas[1] - np.pi / 4), -(thetas[1] - thetas[0] + np.pi / 4)]
        for a in range(2):
            px = R.T @ (y[3 + 3 * a : 5 + 3 * a] - y[0:2])
            th = thetas[a]
            phi = px - np.array([2 * np.cos(th), np.sin(th)])
            fp = np.array([-2 * np.sin(th), np.cos(th)])
            u = xdot_d - R @ S @ px + R @ (fp - phi)
            thdot = 1.0 + phi @ fp + c[a]
            np.testing.assert_allclose(dy[3 + 3 * a : 5 + 3 * a], u, atol=1e-13)
            np.testing.assert_allclose(dy[5 + 3 * a], thdot, atol=1e-13)


def test_lyapunov_decreases_without_coordination():
    """Along chi_P (no consensus), dV/dt = -|grad_xi V|^2 (docs/theory.md section 3; G = K = I)."""
    rng = np.random.default_rng(2)
    for f, fp, n in [(ref.ellipse, ref.ellipse_prime, 2), (ref.lissajous, ref.lissajous_prime, 3)]:
        for _ in range(5):
            px = rng.normal(size=n) * 2
            th = rng.normal()
            chi_x, chi_th = ref.field_in_P(px, th, f, fp, np.ones(n))
            phi = px - f(th)
            grad = np.concatenate([phi, [-phi @ fp(th)]])
            vdot = phi @ chi_x + (-phi @ fp(th)) * chi_th
            np.testing.assert_allclose(vdot, -grad @ grad, atol=1e-12)
