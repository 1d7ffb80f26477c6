"""Tests of the scalar measures: path error, field norm, Lyapunov value, coordination error."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.model.field import GuidingField
from coopgvf.model.formation import Formation
from coopgvf.model.metrics import coordination_error, field_norm, lyapunov, path_error
from coopgvf.model.paths import Circle, Ellipse, Lissajous, Trefoil

SETTINGS = settings(max_examples=60, deadline=None, database=None)
coord = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
theta_st = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
gain = st.floats(0.1, 5.0, allow_nan=False, allow_infinity=False)


def vec(elem, n):
    return st.lists(elem, min_size=n, max_size=n).map(np.array)


def ellipse_f(theta):
    return np.array([2 * np.cos(theta), np.sin(theta)])


def ellipse_fp(theta):
    return np.array([-2 * np.sin(theta), np.cos(theta)])


def paper3d_f(theta):
    return np.array([2 * np.cos(theta), np.sin(theta), np.cos(theta / 2)])


def paper3d_fp(theta):
    return np.array([-2 * np.sin(theta), np.cos(theta), -0.5 * np.sin(theta / 2)])


CASES = {
    "ellipse": (Ellipse(2.0, 1.0), ellipse_f, ellipse_fp),
    "paper_3d": (Lissajous.paper_3d(), paper3d_f, paper3d_fp),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_path_error_direct(name):
    path, f, _ = CASES[name]

    @given(x=vec(coord, path.dim), theta=theta_st)
    @SETTINGS
    def check(x, theta):
        want = np.sqrt(np.sum((x - f(theta)) ** 2))
        assert float(path_error(path, x, theta)) == pytest.approx(want, rel=1e-12, abs=1e-12)

    check()


@pytest.mark.parametrize("name", sorted(CASES))
def test_field_norm_and_lyapunov_direct(name):
    path, f, fp = CASES[name]
    n = path.dim

    @given(x=vec(coord, n), theta=theta_st, k=vec(gain, n), g=gain, g_x=vec(gain, n))
    @SETTINGS
    def check(x, theta, k, g, g_x):
        field = GuidingField(path, k=k, g=g, g_x=g_x)
        s = (-1.0) ** n
        phi = x - f(theta)
        chi_x = s * fp(theta) - g_x * k * phi
        chi_theta = s + g * np.sum(k * phi * fp(theta))
        want_norm = np.sqrt(np.sum(chi_x**2) + chi_theta**2)
        assert float(field_norm(field, x, theta)) == pytest.approx(want_norm, rel=1e-10)
        want_v = 0.5 * np.sum(k * phi**2)
        assert float(lyapunov(field, x, theta)) == pytest.approx(want_v, rel=1e-12, abs=1e-14)

    check()


def test_metrics_vectorised():
    path = Trefoil(dim=3)
    field = GuidingField(path, k=[1.0, 2.0, 0.5], g=0.8)
    rng = np.random.default_rng(2)
    x = rng.uniform(-3, 3, size=(7, 4, 3))
    theta = rng.uniform(-5, 5, size=(7, 4))
    pe, fn, ly = path_error(path, x, theta), field_norm(field, x, theta), lyapunov(field, x, theta)
    assert pe.shape == fn.shape == ly.shape == (7, 4)
    for i in range(7):
        for j in range(4):
            assert pe[i, j] == pytest.approx(float(path_error(path, x[i, j], theta[i, j])))
            assert fn[i, j] == pytest.approx(float(field_norm(field, x[i, j], theta[i, j])))
            assert ly[i, j] == pytest.approx(float(lyapunov(field, x[i, j], theta[i, j])))


def test_metric_doc_values():
    assert float(path_error(Circle(1.0), [2.0, 0.0], 0.0)) == pytest.approx(1.0)
    # on the path: zero error, zero Lyapunov value, |chi| = |(f', 1)|
    field = GuidingField(Ellipse(2.0, 1.0))
    x = ellipse_f(0.3)
    assert float(path_error(field.path, x, 0.3)) == pytest.approx(0.0, abs=1e-15)
    assert float(lyapunov(field, x, 0.3)) == pytest.approx(0.0, abs=1e-30)
    assert float(field_norm(field, x, 0.3)) == pytest.approx(
        np.sqrt(np.sum(ellipse_fp(0.3) ** 2) + 1.0)
    )


@given(theta=vec(st.floats(-10, 10), 4), offsets=vec(st.floats(-3, 3), 4))
@SETTINGS
def test_coordination_error_direct(theta, offsets):
    edges = [(1, 2), (3, 2), (3, 4), (1, 4)]
    # consistent around the cycle 1-2-3-4-1: D12 - D32 + D34 - D14 = 0
    offsets = offsets.copy()
    offsets[3] = offsets[0] - offsets[1] + offsets[2]
    fm = Formation(4, edges, offsets)
    want = [theta[i - 1] - theta[j - 1] - d for (i, j), d in zip(edges, offsets, strict=True)]
    np.testing.assert_allclose(coordination_error(fm, theta), want, atol=1e-12)
    stack = np.stack([theta, theta + 1.0, 2 * theta])
    out = coordination_error(fm, stack)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out[1], want, atol=1e-12)  # a common shift changes nothing
