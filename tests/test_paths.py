"""Tests of the paths ``f(theta)`` (docs/theory.md section 2).

Every derivative is checked against independent central differences written here (not the
library's own finite-difference helper), every closed form against the formula written out by
hand, and every period against ``f(theta + T) = f(theta)``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from coopgvf.errors import CoopGVFError, PathError
from coopgvf.model.paths import (
    AbstractPath,
    Circle,
    Ellipse,
    ExpressionPath,
    FigureEight,
    Helix,
    Lemniscate,
    Line,
    Lissajous,
    SplinePath,
    Trefoil,
    TrigPath,
    finite_difference_derivative,
)

SETTINGS = settings(max_examples=60, deadline=None, database=None)
finite = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)

OPEN_WAYPOINTS = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, -0.3], [3.5, 1.0], [4.0, 2.5]])
CLOSED_WAYPOINTS = np.array([[2.0, 0.0], [0.5, 1.2], [-1.5, 0.8], [-1.8, -0.9], [0.4, -1.3]])
WAYPOINTS_3D = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.5], [2.0, 0.0, 1.0], [1.0, -1.0, 1.5]])


def _paths() -> dict[str, AbstractPath]:
    return {
        "line2": Line([1.0, -2.0], [3.0, -1.0]),
        "line3": Line([0.0, 1.0, 2.0], [0.5, -0.2, 1.0]),
        "circle": Circle(1.5, center=(1.0, -1.0)),
        "ellipse": Ellipse(2.0, 1.0),
        "lissajous2": Lissajous([1.5, 0.7], [2.0, 3.0], [0.3, -0.2], [0.1, 0.2]),
        "paper_3d": Lissajous.paper_3d(),
        "trefoil2": Trefoil(1.3, dim=2),
        "trefoil3": Trefoil(0.8, dim=3),
        "lemniscate": Lemniscate(2.0, 1.0),
        "figure_eight": FigureEight(1.0, 3.0),
        "helix": Helix(1.2, 0.7),
        "expression": ExpressionPath("2*cos(theta) + 0.1*theta", "sin(2*theta)*cos(theta)"),
        "expression3": ExpressionPath("cos(s)", "sin(s)", "s/3", variable="s"),
        "spline_open": SplinePath(OPEN_WAYPOINTS),
        "spline_closed": SplinePath(CLOSED_WAYPOINTS, closed=True),
        "spline_open3": SplinePath(WAYPOINTS_3D),
        "spline_closed3": SplinePath(WAYPOINTS_3D, closed=True),
    }


PATHS = _paths()
PATH_IDS = sorted(PATHS)

# Samples include points beyond the ends of the open splines (length about 6.5 and 4.5).
THETAS = np.concatenate([np.linspace(-7.3, 9.1, 37), [0.0, 1e-3, -1e-3, np.pi, 2 * np.pi]])


def fd1(func, theta, h=1e-6):
    """Independent central difference of order 1."""
    return (func(theta + h) - func(theta - h)) / (2 * h)


def fd2(func, theta, h=1e-4):
    """Independent central second difference."""
    return (func(theta + h) - 2 * func(theta) + func(theta - h)) / h**2


def _scale(a):
    return 1.0 + float(np.max(np.abs(a)))


# --- finite-difference checks of f' and f'' for every path -----------------------------------


@pytest.mark.parametrize("name", PATH_IDS)
def test_first_derivative_matches_finite_differences(name):
    path = PATHS[name]
    exact = path.derivative(THETAS, 1)
    approx = fd1(path.evaluate, THETAS)
    np.testing.assert_allclose(exact, approx, rtol=0, atol=1e-7 * _scale(exact))


@pytest.mark.parametrize("name", PATH_IDS)
def test_second_derivative_matches_finite_differences(name):
    path = PATHS[name]
    exact = path.derivative(THETAS, 2)
    # of the analytic first derivative (tight) ...
    approx = fd1(lambda t: path.derivative(t, 1), THETAS)
    np.testing.assert_allclose(exact, approx, rtol=0, atol=1e-5 * _scale(exact))
    # ... and the second difference of f itself (looser: round-off of h**-2)
    approx2 = fd2(path.evaluate, THETAS)
    np.testing.assert_allclose(exact, approx2, rtol=0, atol=2e-5 * _scale(exact))


@pytest.mark.parametrize("name", PATH_IDS)
def test_derivative_order_zero_is_evaluate(name):
    path = PATHS[name]
    np.testing.assert_array_equal(path.derivative(THETAS, 0), path.evaluate(THETAS))
    np.testing.assert_array_equal(path(THETAS), path.evaluate(THETAS))


@pytest.mark.parametrize("name", PATH_IDS)
def test_evaluate_with_derivatives_matches_individual_calls(name):
    path = PATHS[name]
    f, d1, d2 = path.evaluate_with_derivatives(THETAS, 2)
    np.testing.assert_allclose(f, path.evaluate(THETAS), rtol=0, atol=1e-14)
    np.testing.assert_allclose(d1, path.derivative(THETAS, 1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(d2, path.derivative(THETAS, 2), rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", ["trefoil3", "paper_3d", "lissajous2", "helix", "expression"])
def test_third_derivative_matches_finite_differences(name):
    path = PATHS[name]
    exact = path.derivative(THETAS, 3)
    approx = fd1(lambda t: path.derivative(t, 2), THETAS)
    np.testing.assert_allclose(exact, approx, rtol=0, atol=1e-6 * _scale(exact))


@given(theta=finite)
@SETTINGS
def test_random_theta_derivatives_trefoil(theta):
    path = PATHS["trefoil3"]
    d1 = path.derivative(theta, 1)
    np.testing.assert_allclose(d1, fd1(path.evaluate, theta), atol=1e-7 * _scale(d1))
    d2 = path.derivative(theta, 2)
    np.testing.assert_allclose(
        d2, fd1(lambda t: path.derivative(t, 1), theta), atol=1e-6 * _scale(d2)
    )


# --- closed forms --------------------------------------------------------------------------


def test_ellipse_known_points():
    e = Ellipse(2.0, 1.0)
    th = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2, np.pi / 4])
    want = np.array([[2.0, 0.0], [0.0, 1.0], [-2.0, 0.0], [0.0, -1.0], [np.sqrt(2), np.sqrt(0.5)]])
    np.testing.assert_allclose(e.evaluate(th), want, atol=1e-14)
    np.testing.assert_allclose(
        e.derivative(th, 1), np.stack([-2 * np.sin(th), np.cos(th)], -1), atol=1e-14
    )
    np.testing.assert_allclose(
        e.derivative(th, 2), np.stack([-2 * np.cos(th), -np.sin(th)], -1), atol=1e-14
    )


@given(theta=finite, a=st.floats(0.1, 5), b=st.floats(0.1, 5), cx=finite, cy=finite)
@SETTINGS
def test_ellipse_and_circle_closed_form(theta, a, b, cx, cy):
    e = Ellipse(a, b, center=(cx, cy))
    np.testing.assert_allclose(
        e.evaluate(theta), [cx + a * np.cos(theta), cy + b * np.sin(theta)], atol=1e-12
    )
    c = Circle(a, center=(cx, cy))
    np.testing.assert_allclose(
        c.evaluate(theta), [cx + a * np.cos(theta), cy + a * np.sin(theta)], atol=1e-12
    )
    np.testing.assert_allclose(
        c.derivative(theta, 1), [-a * np.sin(theta), a * np.cos(theta)], atol=1e-12
    )


@given(theta=finite)
@SETTINGS
def test_paper_3d_closed_form(theta):
    p = Lissajous.paper_3d()
    assert p.dim == 3
    np.testing.assert_allclose(
        p.evaluate(theta), [2 * np.cos(theta), np.sin(theta), np.cos(theta / 2)], atol=1e-13
    )
    np.testing.assert_allclose(
        p.derivative(theta, 1),
        [-2 * np.sin(theta), np.cos(theta), -0.5 * np.sin(theta / 2)],
        atol=1e-13,
    )
    np.testing.assert_allclose(
        p.derivative(theta, 2),
        [-2 * np.cos(theta), -np.sin(theta), -0.25 * np.cos(theta / 2)],
        atol=1e-13,
    )


@given(theta=finite, scale=st.floats(0.1, 3))
@SETTINGS
def test_trefoil_closed_form(theta, scale):
    t = theta
    want = scale * np.array(
        [np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]
    )
    np.testing.assert_allclose(Trefoil(scale).evaluate(t), want, atol=1e-12)
    np.testing.assert_allclose(Trefoil(scale, dim=2).evaluate(t), want[:2], atol=1e-12)
    dwant = scale * np.array(
        [np.cos(t) + 4 * np.cos(2 * t), -np.sin(t) + 4 * np.sin(2 * t), -3 * np.cos(3 * t)]
    )
    np.testing.assert_allclose(Trefoil(scale).derivative(t, 1), dwant, atol=1e-11)


@given(theta=finite, a=st.floats(0.1, 5), b=st.floats(0.1, 5))
@SETTINGS
def test_lemniscate_closed_form(theta, a, b):
    t = theta
    want = [a * np.cos(t), b * np.sin(t) * np.cos(t)]
    np.testing.assert_allclose(Lemniscate(a, b).evaluate(t), want, atol=1e-12)
    np.testing.assert_allclose(FigureEight(a, b).evaluate(t), want, atol=1e-12)
    np.testing.assert_allclose(
        Lemniscate(a, b).derivative(t, 1), [-a * np.sin(t), b * np.cos(2 * t)], atol=1e-12
    )
    assert FigureEight is Lemniscate


def test_lemniscate_crosses_itself_at_origin():
    p = Lemniscate(2.0, 1.0)
    np.testing.assert_allclose(p.evaluate(np.pi / 2), [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.evaluate(3 * np.pi / 2), [0.0, 0.0], atol=1e-15)


@given(theta=finite, r=st.floats(0.1, 5), pitch=st.floats(-3, 3))
@SETTINGS
def test_helix_closed_form(theta, r, pitch):
    h = Helix(r, pitch)
    want = [r * np.cos(theta), r * np.sin(theta), pitch * theta / (2 * np.pi)]
    np.testing.assert_allclose(h.evaluate(theta), want, atol=1e-12)
    np.testing.assert_allclose(
        h.derivative(theta, 1),
        [-r * np.sin(theta), r * np.cos(theta), pitch / (2 * np.pi)],
        atol=1e-12,
    )


@given(theta=finite)
@SETTINGS
def test_line_closed_form(theta):
    p, d = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.4, -1.2])
    line = Line(p, d)
    np.testing.assert_allclose(line.evaluate(theta), p + theta * d, atol=1e-12)
    np.testing.assert_allclose(line.derivative(theta, 1), d, atol=1e-15)
    np.testing.assert_allclose(line.derivative(theta, 2), np.zeros(3), atol=1e-15)


@given(theta=finite)
@SETTINGS
def test_generic_lissajous_closed_form(theta):
    amp, freq, ph, off = [1.5, 0.7], [2.0, 3.0], [0.3, -0.2], [0.1, 0.2]
    p = Lissajous(amp, freq, ph, off)
    want = [off[i] + amp[i] * np.cos(freq[i] * theta + ph[i]) for i in range(2)]
    np.testing.assert_allclose(p.evaluate(theta), want, atol=1e-12)
    dwant = [-amp[i] * freq[i] * np.sin(freq[i] * theta + ph[i]) for i in range(2)]
    np.testing.assert_allclose(p.derivative(theta, 1), dwant, atol=1e-12)


def test_trigpath_unit_circle():
    p = TrigPath([0, 0], [0, 0], [[1.0], [1.0]], [[1.0], [1.0]], [[0.0], [-np.pi / 2]])
    th = np.linspace(-3, 3, 11)
    np.testing.assert_allclose(p.evaluate(th), np.stack([np.cos(th), np.sin(th)], -1), atol=1e-14)
    assert p.period == pytest.approx(2 * np.pi)


# --- periods ---------------------------------------------------------------------------------


def _perimeter(w):
    closed = np.vstack([w, w[:1]])
    return float(np.sum(np.linalg.norm(np.diff(closed, axis=0), axis=1)))


@pytest.mark.parametrize(
    ("name", "period"),
    [
        ("ellipse", 2 * np.pi),
        ("circle", 2 * np.pi),
        ("paper_3d", 4 * np.pi),
        ("trefoil2", 2 * np.pi),
        ("trefoil3", 2 * np.pi),
        ("lemniscate", 2 * np.pi),
        ("figure_eight", 2 * np.pi),
        ("lissajous2", 2 * np.pi),
        ("helix", None),
        ("line2", None),
        ("line3", None),
        ("spline_open", None),
        ("spline_open3", None),
        ("expression", None),
        ("spline_closed", _perimeter(CLOSED_WAYPOINTS)),
        ("spline_closed3", _perimeter(WAYPOINTS_3D)),
    ],
)
def test_period(name, period):
    path = PATHS[name]
    if period is None:
        assert path.period is None
        assert not path.is_closed
    else:
        assert path.period == pytest.approx(period, rel=1e-12)
        assert path.is_closed
        np.testing.assert_allclose(
            path.evaluate(THETAS + path.period), path.evaluate(THETAS), atol=1e-10
        )
        np.testing.assert_allclose(
            path.derivative(THETAS + path.period, 1), path.derivative(THETAS, 1), atol=1e-9
        )


@pytest.mark.parametrize(
    ("freq", "period"),
    [
        ([2.0, 4.0], np.pi),
        ([1.5, 1.0], 4 * np.pi),
        ([2.0, 3.0], 2 * np.pi),
        ([0.5, 0.25], 8 * np.pi),
    ],
)
def test_lissajous_common_period(freq, period):
    p = Lissajous([1.0, 1.0], freq, [0.1, 0.2])
    assert p.period == pytest.approx(period, rel=1e-12)
    np.testing.assert_allclose(p.evaluate(THETAS + period), p.evaluate(THETAS), atol=1e-10)
    # smallest period: half of it does not bring the path back
    assert not np.allclose(p.evaluate(THETAS + period / 2), p.evaluate(THETAS), atol=1e-6)


def test_incommensurate_lissajous_has_no_period():
    assert Lissajous([1.0, 1.0], [1.0, np.sqrt(2.0)]).period is None


def test_paper_3d_period_is_not_2pi():
    p = Lissajous.paper_3d()
    # cos(theta/2) changes sign after 2 pi: the path closes only after 4 pi
    assert not np.allclose(p.evaluate(THETAS + 2 * np.pi), p.evaluate(THETAS), atol=1e-6)


@given(theta=finite)
@SETTINGS
def test_closed_paths_periodic_random(theta):
    for name in ("ellipse", "paper_3d", "trefoil3", "lemniscate", "spline_closed"):
        p = PATHS[name]
        np.testing.assert_allclose(p.evaluate(theta + p.period), p.evaluate(theta), atol=1e-10)
        np.testing.assert_allclose(
            p.evaluate(theta - 3 * p.period), p.evaluate(theta), atol=1e-9
        )


# --- vectorisation ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", PATH_IDS)
@pytest.mark.parametrize("order", [0, 1, 2])
def test_vectorisation_shapes(name, order):
    path = PATHS[name]
    n = path.dim
    scalar = path.derivative(0.7, order)
    assert scalar.shape == (n,)
    assert path.derivative(np.float64(0.7), order).shape == (n,)
    m = path.derivative(np.linspace(-2, 9, 5), order)
    assert m.shape == (5, n)
    grid = np.array([[-8.0, -0.2, 0.0], [0.3, 4.4, 12.0]])
    ab = path.derivative(grid, order)
    assert ab.shape == (2, 3, n)
    for i in range(2):
        for j in range(3):
            np.testing.assert_allclose(ab[i, j], path.derivative(grid[i, j], order), atol=1e-13)
    np.testing.assert_allclose(m[1], path.derivative(np.linspace(-2, 9, 5)[1], order), atol=1e-13)


def test_expression_constant_component_broadcasts():
    p = ExpressionPath("1", "theta")
    assert p.evaluate(np.zeros((2, 3))).shape == (2, 3, 2)
    np.testing.assert_array_equal(p.evaluate(np.zeros((2, 3)))[..., 0], np.ones((2, 3)))
    np.testing.assert_array_equal(p.derivative(np.zeros(4), 1), np.tile([0.0, 1.0], (4, 1)))
    np.testing.assert_array_equal(p.derivative(0.5, 2), [0.0, 0.0])


# --- splines ---------------------------------------------------------------------------------


def _knots(w, closed):
    nodes = np.vstack([w, w[:1]]) if closed else w
    return nodes, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(nodes, axis=0), axis=1))])


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("w", [OPEN_WAYPOINTS, CLOSED_WAYPOINTS, WAYPOINTS_3D])
def test_spline_passes_through_waypoints(w, closed):
    s = SplinePath(w, closed=closed)
    nodes, knots = _knots(w, closed)
    np.testing.assert_allclose(s.evaluate(knots), nodes, atol=1e-12)
    assert s.dim == w.shape[1]


def test_closed_spline_drops_repeated_last_point():
    a = SplinePath(CLOSED_WAYPOINTS, closed=True)
    b = SplinePath(np.vstack([CLOSED_WAYPOINTS, CLOSED_WAYPOINTS[:1]]), closed=True)
    assert b.period == pytest.approx(a.period)
    np.testing.assert_allclose(b.evaluate(THETAS), a.evaluate(THETAS), atol=1e-12)


@pytest.mark.parametrize("w", [OPEN_WAYPOINTS, WAYPOINTS_3D])
def test_open_spline_linear_beyond_ends_and_c1(w):
    s = SplinePath(w)
    _, knots = _knots(w, False)
    length = knots[-1]
    ref = CubicSpline(knots, w, bc_type="natural")
    inside = np.linspace(0, length, 23)
    np.testing.assert_allclose(s.evaluate(inside), ref(inside), atol=1e-12)
    start_slope, end_slope = ref(0.0, 1), ref(length, 1)
    before = np.linspace(-6.0, -1e-9, 9)
    after = length + np.linspace(1e-9, 6.0, 9)
    np.testing.assert_allclose(s.evaluate(before), w[0] + before[:, None] * start_slope, atol=1e-12)
    np.testing.assert_allclose(
        s.evaluate(after), w[-1] + (after - length)[:, None] * end_slope, atol=1e-12
    )
    np.testing.assert_allclose(s.derivative(before, 1), np.tile(start_slope, (9, 1)), atol=1e-12)
    np.testing.assert_allclose(s.derivative(after, 1), np.tile(end_slope, (9, 1)), atol=1e-12)
    np.testing.assert_array_equal(s.derivative(before, 2), 0.0)
    np.testing.assert_array_equal(s.derivative(after, 2), 0.0)
    # C1 (in fact C2, natural end conditions) across both ends
    eps = 1e-7
    for end in (0.0, length):
        for order in (0, 1, 2):
            np.testing.assert_allclose(
                s.derivative(end - eps, order), s.derivative(end + eps, order), atol=1e-5
            )
        np.testing.assert_allclose(s.derivative(end, 2), 0.0, atol=1e-10)


@pytest.mark.parametrize("w", [CLOSED_WAYPOINTS, WAYPOINTS_3D])
def test_closed_spline_smooth_across_seam(w):
    s = SplinePath(w, closed=True)
    eps = 1e-7
    for seam in (0.0, s.period, -s.period):
        for order in (0, 1, 2):
            np.testing.assert_allclose(
                s.derivative(seam - eps, order), s.derivative(seam + eps, order), atol=1e-5
            )


def test_spline_parameter_is_close_to_arc_length():
    # chord-length parametrisation of a finely sampled circle: speed close to 1
    th = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    s = SplinePath(np.stack([np.cos(th), np.sin(th)], -1), closed=True)
    speed = np.linalg.norm(s.derivative(np.linspace(0, s.period, 200), 1), axis=-1)
    np.testing.assert_allclose(speed, 1.0, atol=1e-3)


# --- ExpressionPath: exact derivatives ---------------------------------------------------------


@given(theta=finite)
@SETTINGS
def test_expression_path_derivatives_exact(theta):
    p = PATHS["expression"]
    t = theta
    f = [2 * np.cos(t) + 0.1 * t, np.sin(2 * t) * np.cos(t)]
    d1 = [-2 * np.sin(t) + 0.1, 2 * np.cos(2 * t) * np.cos(t) - np.sin(2 * t) * np.sin(t)]
    d2 = [
        -2 * np.cos(t),
        -4 * np.sin(2 * t) * np.cos(t)
        - 2 * np.cos(2 * t) * np.sin(t)
        - 2 * np.cos(2 * t) * np.sin(t)
        - np.sin(2 * t) * np.cos(t),
    ]
    np.testing.assert_allclose(p.evaluate(t), f, atol=1e-12)
    np.testing.assert_allclose(p.derivative(t, 1), d1, atol=1e-12)
    np.testing.assert_allclose(p.derivative(t, 2), d2, atol=1e-12)


@given(theta=finite)
@SETTINGS
def test_expression_path_equals_paper_3d(theta):
    p = ExpressionPath("2*cos(theta)", "sin(theta)", "cos(theta/2)", period=4 * np.pi)
    q = Lissajous.paper_3d()
    assert p.period == pytest.approx(4 * np.pi)
    for order in (0, 1, 2, 3):
        np.testing.assert_allclose(p.derivative(theta, order), q.derivative(theta, order),
                                   atol=1e-12)


def test_expression_path_custom_variable():
    p = PATHS["expression3"]
    np.testing.assert_allclose(p.evaluate(3.0), [np.cos(3.0), np.sin(3.0), 1.0], atol=1e-14)
    np.testing.assert_allclose(p.derivative(3.0, 2), [-np.cos(3.0), -np.sin(3.0), 0.0], atol=1e-14)


# --- the base-class finite-difference fallback -------------------------------------------------


class EvaluateOnly(AbstractPath):
    """A path that implements only ``evaluate``: every derivative comes from the base class."""

    def __init__(self, inner: AbstractPath):
        self.inner = inner
        self.dim = inner.dim
        self.period = inner.period

    def evaluate(self, theta):
        return self.inner.evaluate(theta)


FALLBACK_IDS = ["ellipse", "paper_3d", "trefoil3", "lemniscate", "helix", "expression",
                "lissajous2", "line3"]


@pytest.mark.parametrize("name", FALLBACK_IDS)
def test_fallback_agrees_with_closed_forms(name):
    exact = PATHS[name]
    fallback = EvaluateOnly(exact)
    th = np.linspace(-6, 6, 25)
    np.testing.assert_array_equal(fallback.derivative(th, 0), exact.evaluate(th))
    d1 = exact.derivative(th, 1)
    np.testing.assert_allclose(fallback.derivative(th, 1), d1, atol=1e-7 * _scale(d1))
    d2 = exact.derivative(th, 2)
    np.testing.assert_allclose(fallback.derivative(th, 2), d2, atol=1e-5 * _scale(d2))
    _, g1, g2 = fallback.evaluate_with_derivatives(th, 2)
    np.testing.assert_allclose(g1, d1, atol=1e-7 * _scale(d1))
    assert g2.shape == (25, exact.dim)
    assert fallback.is_closed == exact.is_closed
    assert fallback.derivative(0.3, 1).shape == (exact.dim,)


def test_finite_difference_helper_orders_1_and_2():
    func = lambda t: np.stack([np.sin(t), np.exp(0.3 * t)], -1)  # noqa: E731
    th = np.linspace(-2, 2, 9)
    np.testing.assert_allclose(
        finite_difference_derivative(func, th, 1),
        np.stack([np.cos(th), 0.3 * np.exp(0.3 * th)], -1),
        atol=1e-9,
    )
    np.testing.assert_allclose(
        finite_difference_derivative(func, th, 2),
        np.stack([-np.sin(th), 0.09 * np.exp(0.3 * th)], -1),
        atol=1e-6,
    )


@pytest.mark.parametrize("order", [3, 4])
def test_fallback_higher_orders_are_accurate(order):
    """Regression: nesting the order-2 stencil once gave a 4th derivative of sin off by ~14."""
    exact = PATHS["ellipse"]
    fallback = EvaluateOnly(exact)
    th = np.linspace(0.0, 3.0, 7)
    np.testing.assert_allclose(
        fallback.derivative(th, order), exact.derivative(th, order), atol=1e-3
    )


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1"])
def test_bad_derivative_order(bad):
    for path in (PATHS["ellipse"], PATHS["expression"], PATHS["spline_open"],
                 EvaluateOnly(PATHS["ellipse"])):
        with pytest.raises(PathError, match="derivative order must be an integer >= 0"):
            path.derivative(0.0, bad)


# --- invalid parameters ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Circle(-1.0), "radius must be a finite number > 0, got -1.0"),
        (lambda: Circle(0.0), "radius must be a finite number > 0"),
        (lambda: Circle(np.nan), "radius must be a finite number > 0"),
        (lambda: Circle(1.0, center=(0.0, 0.0, 0.0)), "center must be 2 numbers"),
        (lambda: Ellipse(-2.0, 1.0), "a must be a finite number > 0"),
        (lambda: Ellipse(2.0, np.inf), "b must be a finite number > 0"),
        (lambda: Helix(radius=-1.0), "radius must be a finite number > 0"),
        (lambda: Helix(1.0, pitch=np.nan), "pitch must be finite"),
        (lambda: Trefoil(scale=0.0), "scale must be a finite number > 0"),
        (lambda: Trefoil(dim=4), "dim of a trefoil must be 2 or 3, got 4"),
        (lambda: Lemniscate(1.0, -1.0), "b must be a finite number > 0"),
        (lambda: Line([0.0, 0.0], [0.0, 0.0]), "direction of a line must be non-zero"),
        (lambda: Line([0.0, 0.0], [1.0, 0.0, 0.0]), "direction must be 2 numbers"),
        (lambda: Line([[0.0, 0.0]], [1.0, 0.0]), "point must be a vector"),
        (lambda: Lissajous([1.0, 2.0], [1.0]), "frequency must be 2 numbers"),
        (lambda: Lissajous([1.0, 2.0], [1.0, 1.0], [0.0]), "phase must be 2 numbers"),
        (lambda: Lissajous([1.0, np.nan], [1.0, 1.0]), "amplitude must be finite"),
        (
            lambda: TrigPath([0, 0], [0, 0], [[1.0], [1.0]], [[1.0, 2.0], [1.0, 2.0]], [[0], [0]]),
            r"frequency must have shape \(2, K\) like amplitude",
        ),
        (lambda: SplinePath([1.0, 2.0, 3.0]), r"waypoints must be an \(m, n\) array"),
        (lambda: SplinePath([[0.0, 0.0]]), "spline needs at least 2 distinct waypoints, got 1"),
        (
            lambda: SplinePath([[0.0, 0.0], [1.0, 0.0]], closed=True),
            "a closed spline needs at least 3 distinct waypoints, got 2",
        ),
        (
            lambda: SplinePath([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 1.0]]),
            "waypoints 2 and 3 coincide",
        ),
        (
            lambda: SplinePath([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]], closed=True),
            "waypoints 1 and 2 coincide",
        ),
        (lambda: SplinePath([[0.0, 0.0], [np.nan, 1.0]]), "waypoints must be finite"),
        (lambda: ExpressionPath(), "needs at least one component formula"),
        (lambda: ExpressionPath("cos(theta)", period=-1.0), "period must be a finite number > 0"),
    ],
)
def test_invalid_parameters_raise_path_error(make, message):
    with pytest.raises(PathError, match=message):
        make()


def test_path_error_is_a_value_error():
    assert issubclass(PathError, CoopGVFError)
    assert issubclass(PathError, ValueError)


def test_expression_path_unknown_symbol_is_refused():
    with pytest.raises(CoopGVFError, match="unknown symbol 'x'"):
        ExpressionPath("cos(x)")


def test_closed_spline_repeated_end_point_counts_once():
    with pytest.raises(PathError, match="at least 3 distinct waypoints, got 2"):
        SplinePath([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]], closed=True)
