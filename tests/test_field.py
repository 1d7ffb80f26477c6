"""Tests of the non-singular guiding vector field (docs/theory.md section 3) and its command (4).

Properties are checked over random paths (Lissajous curves with random amplitudes and
frequencies, ellipses, circles, trefoils, lemniscates, helices), random points and random
positive gains, in both travel directions.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.errors import CoopGVFError
from coopgvf.model.field import GuidingField, inertial_command
from coopgvf.model.paths import (
    Circle,
    Ellipse,
    ExpressionPath,
    Helix,
    Lemniscate,
    Lissajous,
    SplinePath,
    Trefoil,
)
from coopgvf.model.rotations import euler_rates_zyx
from coopgvf.model.transforms import Rigid2D, Rigid3D

SETTINGS = settings(max_examples=80, deadline=None, database=None)
coord = st.floats(-5.0, 5.0, allow_nan=False, allow_infinity=False)
big = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
thetas = st.floats(-15.0, 15.0, allow_nan=False, allow_infinity=False)
pos_gain = st.floats(0.05, 10.0, allow_nan=False, allow_infinity=False)
amp = st.floats(0.2, 3.0, allow_nan=False, allow_infinity=False)
freq = st.floats(0.2, 3.0, allow_nan=False, allow_infinity=False)
phase = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)


def vec(elem, n):
    return st.lists(elem, min_size=n, max_size=n).map(np.array)


@st.composite
def paths(draw):
    kind = draw(
        st.sampled_from(
            ["lissajous", "ellipse", "circle", "trefoil", "lemniscate", "helix", "paper_3d"]
        )
    )
    if kind == "lissajous":
        n = draw(st.sampled_from([2, 3]))
        return Lissajous(draw(vec(amp, n)), draw(vec(freq, n)), draw(vec(phase, n)),
                         draw(vec(coord, n)))
    if kind == "ellipse":
        return Ellipse(draw(amp), draw(amp), center=draw(vec(coord, 2)))
    if kind == "circle":
        return Circle(draw(amp), center=draw(vec(coord, 2)))
    if kind == "trefoil":
        return Trefoil(draw(st.floats(0.2, 2.0)), dim=draw(st.sampled_from([2, 3])))
    if kind == "lemniscate":
        return Lemniscate(draw(amp), draw(amp))
    if kind == "helix":
        return Helix(draw(amp), draw(st.floats(-3.0, 3.0)))
    return Lissajous.paper_3d()


@st.composite
def setups(draw, point=coord):
    """A random field (path, gains, direction) and a random point (P X, theta)."""
    path = draw(paths())
    n = path.dim
    field = GuidingField(
        path,
        k=draw(vec(pos_gain, n)),
        g=draw(pos_gain),
        g_x=draw(vec(pos_gain, n)),
        direction=draw(st.sampled_from([1, -1])),
    )
    return field, draw(vec(point, n)), draw(thetas)


def hand_field(field, x, theta):
    """chi_P written out from docs/theory.md section 3, using only the path's f and f'."""
    n = field.dim
    s = field.direction * (-1) ** n
    f = field.path.evaluate(theta)
    fp = field.path.derivative(theta, 1)
    phi = x - f
    chi_x = s * fp - field.g_x * field.k * phi
    chi_theta = s + field.g * np.sum(field.k * phi * fp)
    return np.concatenate([chi_x, [chi_theta]])


def fd_grad(func, xi, h=1e-6):
    """Central-difference gradient of a scalar function of xi = (P X, theta)."""
    out = np.zeros_like(xi)
    for k in range(len(xi)):
        e = np.zeros_like(xi)
        e[k] = h
        out[k] = (func(xi + e) - func(xi - e)) / (2 * h)
    return out


# --- the field's definition ------------------------------------------------------------------


@given(setup=setups())
@SETTINGS
def test_field_equals_formula(setup):
    field, x, theta = setup
    chi = field.extended(x, theta)
    assert chi.shape == (field.dim + 1,)
    want = hand_field(field, x, theta)
    np.testing.assert_allclose(chi, want, atol=1e-10 * (1 + np.max(np.abs(want))))
    # chi_P = wedge - G grad_xi V, G = diag(g_x, g)
    gmat = np.concatenate([field.g_x, [field.g]])
    np.testing.assert_allclose(
        chi,
        field.wedge(theta) - gmat * field.grad_lyapunov(x, theta),
        atol=1e-10 * (1 + np.max(np.abs(want))),
    )


@given(setup=setups())
@SETTINGS
def test_components_extended_norm_consistency(setup):
    field, x, theta = setup
    chi_x, chi_theta = field.components(x, theta)
    chi = field.extended(x, theta)
    assert chi_x.shape == (field.dim,) and np.shape(chi_theta) == ()
    np.testing.assert_array_equal(chi[:-1], chi_x)
    assert chi[-1] == chi_theta
    np.testing.assert_array_equal(field(x, theta), chi)
    assert field.norm(x, theta) == pytest.approx(np.sqrt(np.sum(chi**2)), rel=1e-14)


# --- the wedge is orthogonal to every grad phi_i -----------------------------------------------


@given(setup=setups())
@SETTINGS
def test_wedge_orthogonal_to_every_grad_phi(setup):
    field, x, theta = setup
    n = field.dim
    wedge = field.wedge(theta)
    assert wedge.shape == (n + 1,)
    xi = np.concatenate([x, [theta]])
    for i in range(n):
        grad_phi_i = fd_grad(lambda z, i=i: field.phi(z[:n], z[n])[i], xi)
        # grad_xi phi_i = (e_i, -f_i'(theta))
        e_i = np.eye(n)[i]
        want = np.concatenate([e_i, [-field.path.derivative(theta, 1)[i]]])
        np.testing.assert_allclose(grad_phi_i, want, atol=1e-7 * (1 + np.max(np.abs(want))))
        assert abs(wedge @ grad_phi_i) <= 1e-7 * (1 + np.max(np.abs(wedge)) ** 2)
        assert abs(wedge @ want) <= 1e-12 * (1 + np.max(np.abs(wedge)) ** 2)
    # wedge = s (f', 1)
    s = field.direction * (-1) ** n
    np.testing.assert_allclose(
        wedge, s * np.concatenate([field.path.derivative(theta, 1), [1.0]]), atol=1e-15
    )


# --- non-singularity ---------------------------------------------------------------------------


def norm_lower_bound(field, theta):
    """inf over P X of |chi_P| at theta (docs/theory.md section 3, minimised over phi exactly).

    With a = K phi, chi_x = s f' - G_x a and chi_theta = s + g a . f'; the residual of this
    affine map of a is smallest along the normal (w, 1), w = g G_x^-1 f', which gives
    |chi|^2 >= (1 + g sum f_i'^2 / g_xi)^2 / (1 + g^2 sum f_i'^2 / g_xi^2) > 0.
    """
    fp = field.path.derivative(theta, 1)
    num = 1.0 + field.g * np.sum(fp**2 / field.g_x)
    den = 1.0 + field.g**2 * np.sum(fp**2 / field.g_x**2)
    return num / np.sqrt(den)


@given(setup=setups(point=big))
@SETTINGS
def test_field_never_vanishes_and_respects_lower_bound(setup):
    field, x, theta = setup
    norm = float(field.norm(x, theta))
    bound = norm_lower_bound(field, theta)
    assert bound > 0
    assert norm > 0
    assert norm >= bound * (1 - 1e-9)


@given(setup=setups())
@SETTINGS
def test_lower_bound_is_attained(setup):
    """The bound is sharp: at the minimising phi the norm equals it (so the bound is right)."""
    field, _, theta = setup
    s = field.sign
    fp = field.path.derivative(theta, 1)
    w = field.g * fp / field.g_x
    c = (s * w @ fp + s) / (1 + w @ w)
    a = (s * fp - c * w) / field.g_x  # K phi at the minimum
    x = field.path.evaluate(theta) + a / field.k
    assert float(field.norm(x, theta)) == pytest.approx(norm_lower_bound(field, theta), rel=1e-9)
    # and it is a minimum: nearby points are not smaller
    rng = np.random.default_rng(0)
    for _ in range(5):
        dx = 1e-3 * rng.standard_normal(field.dim)
        assert field.norm(x + dx, theta) >= field.norm(x, theta) * (1 - 1e-12)


@given(setup=setups())
@SETTINGS
def test_chi_x_zero_forces_nonzero_chi_theta(setup):
    """chi_x = 0 iff K phi = s G_x^-1 f'; then chi_theta = s (1 + g sum f_i'^2 / g_xi)."""
    field, _, theta = setup
    s = field.sign
    fp = field.path.derivative(theta, 1)
    x = field.path.evaluate(theta) + s * fp / (field.g_x * field.k)
    chi_x, chi_theta = field.components(x, theta)
    np.testing.assert_allclose(chi_x, 0.0, atol=1e-10 * (1 + np.max(np.abs(fp))))
    want = s * (1 + field.g * np.sum(fp**2 / field.g_x))
    assert float(chi_theta) == pytest.approx(want, rel=1e-10)
    assert np.sign(chi_theta) == s


@pytest.mark.parametrize(
    "path",
    [Trefoil(dim=2), Lemniscate(2.0, 1.0), Lissajous([1.0, 1.0], [3.0, 2.0])],
    ids=["trefoil2", "lemniscate", "lissajous32"],
)
def test_no_singular_point_at_self_intersections(path):
    """Self-crossing paths: the extended field does not vanish on a dense grid around them."""
    field = GuidingField(path)
    g = np.linspace(-4, 4, 41)
    xx, yy = np.meshgrid(g, g)
    pts = np.stack([xx, yy], -1)
    for theta in np.linspace(0, 2 * np.pi, 13):
        assert np.min(field.norm(pts, theta)) >= 1.0 - 1e-12  # bound >= 1 when g = g_x = 1


# --- Lyapunov decrease ---------------------------------------------------------------------------


@given(setup=setups())
@SETTINGS
def test_grad_lyapunov_matches_finite_differences(setup):
    field, x, theta = setup
    n = field.dim
    xi = np.concatenate([x, [theta]])
    grad = field.grad_lyapunov(x, theta)
    fd = fd_grad(lambda z: field.lyapunov(z[:n], z[n]), xi)
    np.testing.assert_allclose(grad, fd, atol=1e-6 * (1 + np.max(np.abs(grad))))
    phi = x - field.path.evaluate(theta)
    assert float(field.lyapunov(x, theta)) == pytest.approx(0.5 * np.sum(field.k * phi**2))


@given(setup=setups())
@SETTINGS
def test_lyapunov_derivative_along_flow(setup):
    """dV/dt = grad_xi V . chi_P = -grad_xi V^T G grad_xi V (no coordination term)."""
    field, x, theta = setup
    n = field.dim
    chi = field.extended(x, theta)
    h = 1e-6
    v_plus = field.lyapunov(x + h * chi[:n], theta + h * chi[n])
    v_minus = field.lyapunov(x - h * chi[:n], theta - h * chi[n])
    vdot = (v_plus - v_minus) / (2 * h)
    phi = x - field.path.evaluate(theta)
    fp = field.path.derivative(theta, 1)
    grad = np.concatenate([field.k * phi, [-np.sum(field.k * phi * fp)]])
    gmat = np.concatenate([field.g_x, [field.g]])
    want = -np.sum(gmat * grad**2)
    # the central difference's truncation, and its round-off: eps |V| / h (about 2e-10 |V|),
    # which a large V at a far random point made exceed the first term once in a fast tier
    tol = 1e-6 * (1 + abs(want) + np.max(np.abs(chi)) ** 2) + 1e-9 * (abs(v_plus) + abs(v_minus))
    assert vdot == pytest.approx(want, abs=tol)
    assert want <= 0.0


# --- sign, direction and the path itself --------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "sign"),
    [
        (Ellipse(2.0, 1.0), 1.0),
        (Lemniscate(), 1.0),
        (Trefoil(dim=2), 1.0),
        (Lissajous.paper_3d(), -1.0),
        (Helix(), -1.0),
        (Trefoil(dim=3), -1.0),
    ],
)
@pytest.mark.parametrize("direction", [1, -1])
def test_sign_on_the_path(path, sign, direction):
    field = GuidingField(path, k=[2.0] * path.dim, g=0.7, direction=direction)
    s = sign * direction
    assert field.sign == s
    for theta in np.linspace(-5, 5, 11):
        x = path.evaluate(theta)
        chi_x, chi_theta = field.components(x, theta)
        assert float(chi_theta) == pytest.approx(s, abs=1e-15)
        np.testing.assert_allclose(chi_x, s * path.derivative(theta, 1), atol=1e-14)
        # on the path chi = wedge, V = 0, grad V = 0
        np.testing.assert_allclose(field.extended(x, theta), field.wedge(theta), atol=1e-14)
        assert float(field.lyapunov(x, theta)) == 0.0
        np.testing.assert_allclose(field.grad_lyapunov(x, theta), 0.0, atol=1e-15)


def test_paper_2d_example_values():
    field = GuidingField(Ellipse(2.0, 1.0), k=1.0)
    np.testing.assert_allclose(field.extended([2.0, 0.0], 0.0), [0.0, 1.0, 1.0], atol=1e-15)
    # off the path at theta = 0: phi = (1, 1), f' = (0, 1)
    np.testing.assert_allclose(field.extended([3.0, 1.0], 0.0), [-1.0, 0.0, 2.0], atol=1e-15)


# --- field Jacobian --------------------------------------------------------------------------


@given(setup=setups())
@SETTINGS
def test_field_jacobian_matches_finite_differences(setup):
    field, x, theta = setup
    n = field.dim
    jac = field.jacobian(x, theta)
    assert jac.shape == (n + 1, n + 1)
    h = 1e-6
    cols = []
    for k in range(n + 1):
        dx = np.zeros(n)
        dth = 0.0
        if k < n:
            dx[k] = h
        else:
            dth = h
        cols.append(
            (field.extended(x + dx, theta + dth) - field.extended(x - dx, theta - dth)) / (2 * h)
        )
    fd = np.stack(cols, -1)  # rows: components of chi, columns: (P X, theta)
    np.testing.assert_allclose(jac, fd, atol=1e-6 * (1 + np.max(np.abs(jac))))


@pytest.mark.parametrize(
    "path",
    [
        ExpressionPath("2*cos(theta)", "sin(theta)"),
        SplinePath([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [1.0, -1.5]], closed=True),
        SplinePath([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 0.0, 0.5]]),
    ],
    ids=["expression", "spline_closed", "spline_open3"],
)
def test_field_jacobian_other_paths(path):
    field = GuidingField(path, k=[1.5] * path.dim, g=0.8, g_x=[0.5] * path.dim)
    rng = np.random.default_rng(3)
    for _ in range(10):
        x, theta = rng.uniform(-3, 3, path.dim), float(rng.uniform(-3, 8))
        jac = field.jacobian(x, theta)
        h = 1e-6
        n = path.dim
        e = np.eye(n + 1) * h
        fd = np.stack(
            [
                (field.extended(x + e[k, :n], theta + e[k, n])
                 - field.extended(x - e[k, :n], theta - e[k, n])) / (2 * h)
                for k in range(n + 1)
            ],
            -1,
        )
        np.testing.assert_allclose(jac, fd, atol=1e-5 * (1 + np.max(np.abs(jac))))


# --- vectorisation --------------------------------------------------------------------------


@pytest.mark.parametrize("path", [Ellipse(2.0, 1.0), Lissajous.paper_3d()], ids=["2d", "3d"])
def test_many_agents_equal_one_by_one(path):
    n = path.dim
    field = GuidingField(path, k=np.linspace(0.5, 2, n), g=0.6, g_x=np.linspace(1, 2, n))
    rng = np.random.default_rng(11)
    x = rng.uniform(-3, 3, size=(4, 3, n))
    theta = rng.uniform(-6, 6, size=(4, 3))
    ext = field.extended(x, theta)
    chi_x, chi_theta = field.components(x, theta)
    jac = field.jacobian(x, theta)
    assert ext.shape == (4, 3, n + 1)
    assert chi_x.shape == (4, 3, n) and chi_theta.shape == (4, 3)
    assert field.norm(x, theta).shape == (4, 3)
    assert field.lyapunov(x, theta).shape == (4, 3)
    assert field.grad_lyapunov(x, theta).shape == (4, 3, n + 1)
    assert jac.shape == (4, 3, n + 1, n + 1)
    for i in range(4):
        for j in range(3):
            np.testing.assert_allclose(ext[i, j], field.extended(x[i, j], theta[i, j]),
                                       atol=1e-13)
            np.testing.assert_allclose(jac[i, j], field.jacobian(x[i, j], theta[i, j]),
                                       atol=1e-13)
            np.testing.assert_allclose(
                field.grad_lyapunov(x, theta)[i, j],
                field.grad_lyapunov(x[i, j], theta[i, j]),
                atol=1e-13,
            )


def _zeta_2d(rng):
    return rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3)


def _zeta_3d(rng):
    att = np.array([0.2, -0.4, 1.0])
    zeta = np.concatenate([rng.uniform(-2, 2, 3), att])
    zetadot = np.concatenate([rng.uniform(-1, 1, 3), euler_rates_zyx(att, rng.uniform(-1, 1, 3))])
    return zeta, zetadot


@pytest.mark.parametrize(
    ("path", "transform", "make_zeta"),
    [(Ellipse(2.0, 1.0), Rigid2D(), _zeta_2d), (Lissajous.paper_3d(), Rigid3D(), _zeta_3d)],
    ids=["rigid2d", "rigid3d"],
)
def test_inertial_command_many_agents_equal_one_by_one(path, transform, make_zeta):
    rng = np.random.default_rng(5)
    n = path.dim
    field = GuidingField(path, k=1.3, g=0.9)
    zeta, zetadot = make_zeta(rng)
    x = rng.uniform(-3, 3, size=(6, n))
    theta = rng.uniform(-4, 4, size=6)
    c = rng.uniform(-1, 1, size=6)
    u, thetadot = inertial_command(field, transform, x, theta, zeta, zetadot, 1.2,
                                   coordination=c, k_c=2.5)
    assert u.shape == (6, n) and thetadot.shape == (6,)
    for i in range(6):
        ui, wi = inertial_command(field, transform, x[i], theta[i], zeta, zetadot, 1.2,
                                  coordination=c[i], k_c=2.5)
        np.testing.assert_allclose(u[i], ui, atol=1e-12)
        assert thetadot[i] == pytest.approx(float(wi), abs=1e-12)
        # thetadot = chi_theta(P X, theta) + k_c c
        xp = transform.forward(x[i], zeta, 1.2)
        assert float(wi) == pytest.approx(float(field.components(xp, theta[i])[1]) + 2.5 * c[i])
    # without coordination thetadot is chi_theta
    _, w0 = inertial_command(field, transform, x, theta, zeta, zetadot, 1.2)
    np.testing.assert_allclose(w0, thetadot - 2.5 * c, atol=1e-12)


def test_inertial_command_doc_example():
    u, w = inertial_command(GuidingField(Ellipse(2, 1)), Rigid2D(), [2.0, 0.0], 0.0,
                            [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(u, [1.0, 1.0], atol=1e-15)
    assert float(w) == pytest.approx(1.0, abs=1e-15)


# --- gains and parameters --------------------------------------------------------------------


def test_scalar_gains_broadcast():
    field = GuidingField(Lissajous.paper_3d(), k=2.0, g=0.5, g_x=3.0)
    np.testing.assert_array_equal(field.k, [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(field.g_x, [3.0, 3.0, 3.0])
    assert field.g == 0.5


def test_g_above_one_is_accepted():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a warning is allowed (docs/theory.md section 5)
        field = GuidingField(Ellipse(2.0, 1.0), g=5.0)
    assert field.g == 5.0


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"k": 0.0}, r"^k must be finite and > 0"),
        ({"k": -1.0}, r"^k must be finite and > 0"),
        ({"k": np.nan}, r"^k must be finite and > 0"),
        ({"k": [1.0, np.inf]}, r"^k must be finite and > 0"),
        ({"k": [1.0, 2.0, 3.0]}, r"^k must be one number or 2 numbers"),
        ({"k": [[1.0, 2.0]]}, r"^k must be one number or 2 numbers"),
        ({"g": 0.0}, r"^g must be finite and > 0"),
        ({"g": -0.5}, r"^g must be finite and > 0"),
        ({"g": np.nan}, r"^g must be finite and > 0"),
        ({"g": [1.0, 1.0]}, r"^g must be one number"),
        ({"g_x": 0.0}, r"^g_x must be finite and > 0"),
        ({"g_x": [1.0, -1.0]}, r"^g_x must be finite and > 0"),
        ({"g_x": [1.0]}, r"^g_x must be one number or 2 numbers"),
        ({"direction": 0}, r"^direction must be \+1 or -1, got 0"),
        ({"direction": 2}, r"^direction must be \+1 or -1"),
    ],
)
def test_invalid_gains(kwargs, pattern):
    with pytest.raises(CoopGVFError, match=pattern):
        GuidingField(Ellipse(2.0, 1.0), **kwargs)


def test_path_must_be_a_path():
    with pytest.raises(CoopGVFError, match="path must be an AbstractPath, got str"):
        GuidingField("ellipse")
