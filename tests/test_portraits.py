"""Field portraits: the ordinary field's singular points, the non-singular field's bound."""

from __future__ import annotations

import argparse

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D
from scipy.optimize import minimize

import coopgvf.studies.portraits as portraits
from coopgvf import Circle, Ellipse, GuidingField, Lemniscate, Lissajous, Trefoil
from coopgvf.cli import field as field_command
from coopgvf.cli import main
from coopgvf.errors import CoopGVFError
from coopgvf.scenario import builtin_text
from coopgvf.studies.portraits import (
    DPI,
    PortraitError,
    find_singular_points,
    implicit_circle,
    implicit_lemniscate,
    min_norm_bound,
    min_norm_point,
    ordinary_field,
    ordinary_field_circle,
    path_samples,
    plot_field_slice,
    plot_figure1,
    singular_points_circle,
)

RED = np.array([0.839, 0.153, 0.157])  # tab:red, the colour of every path


# a grid over [-2, 2]^2 that avoids a disc of radius 0.05 about the centre
_G = np.linspace(-2.0, 2.0, 81)
_GX, _GY = np.meshgrid(_G, _G)
_AWAY = np.hypot(_GX, _GY) > 0.05
GRID_X, GRID_Y = _GX[_AWAY], _GY[_AWAY]


def _args(source, out=None, theta=None, overrides=()):
    return argparse.Namespace(source=source, out=None if out is None else str(out), theta=theta,
                              overrides=list(overrides), debug=False)


# -- the ordinary field -------------------------------------------------------------------------
@pytest.mark.parametrize("radius, k", [(1.0, 1.0), (2.0, 0.3), (0.5, 4.0)])
def test_ordinary_circle_field_vanishes_at_the_centre_only(radius, k):
    assert np.linalg.norm(ordinary_field_circle(0.0, 0.0, radius, k)) < 1e-12
    chi = ordinary_field_circle(GRID_X, GRID_Y, radius, k)
    norm = np.linalg.norm(chi, axis=-1)
    # |chi| = |grad phi| sqrt(1 + k^2 phi^2) >= |grad phi| = 2 |X| >= 0.1 away from the centre
    phi = GRID_X**2 + GRID_Y**2 - radius**2
    np.testing.assert_allclose(norm, 2 * np.hypot(GRID_X, GRID_Y) * np.sqrt(1 + k**2 * phi**2),
                               rtol=1e-12)
    assert norm.min() >= 0.1 - 1e-12


def test_ordinary_field_is_the_yao_field_written_out():
    x, y, r, k = 0.7, -1.1, 1.5, 0.8
    phi = x**2 + y**2 - r**2
    gx, gy = 2 * x, 2 * y
    want = np.array([-gy, gx]) - k * phi * np.array([gx, gy])  # E grad phi - k phi grad phi
    np.testing.assert_allclose(ordinary_field_circle(x, y, r, k), want, rtol=1e-14)
    f, g = implicit_circle(r)
    np.testing.assert_allclose(ordinary_field(f, g, x, y, k), want, rtol=1e-14)
    # on the circle: the tangent, counter-clockwise, of length |grad phi| = 2 r
    t = np.linspace(0, 2 * np.pi, 13)
    on = ordinary_field_circle(r * np.cos(t), r * np.sin(t), r, k)
    np.testing.assert_allclose(on, 2 * r * np.stack([-np.sin(t), np.cos(t)], axis=-1),
                               atol=1e-12)


def test_singular_point_finder_returns_the_centre():
    np.testing.assert_array_equal(singular_points_circle(1.0), [[0.0, 0.0]])
    phi, grad = implicit_circle(1.0)
    found = find_singular_points(phi, grad, (-2, 2, -2, 2), k=1.0)
    assert found.shape == (1, 2)
    assert np.linalg.norm(found[0]) < 1e-9
    # off-centre circle, grid that does not contain the centre: root refines it
    phi, grad = implicit_circle(0.8, center=(0.31, -0.47))
    found = find_singular_points(phi, grad, (-1.9, 2.3, -2.1, 1.7), k=2.0, resolution=37)
    np.testing.assert_allclose(found, [[0.31, -0.47]], atol=1e-9)
    np.testing.assert_allclose(singular_points_circle(0.8, center=(0.31, -0.47)), found,
                               atol=1e-9)


def test_singular_point_finder_on_the_lemniscate():
    phi, grad = implicit_lemniscate(2.0, 2.0)
    found = find_singular_points(phi, grad, (-3, 3, -2, 2), k=1.0)
    # the crossing and the two lobe centres (+-a/sqrt 2, 0)
    np.testing.assert_allclose(found, [[-np.sqrt(2), 0], [0, 0], [np.sqrt(2), 0]], atol=1e-8)
    for z in found:
        assert np.linalg.norm(ordinary_field(phi, grad, *z, k=1.0)) < 1e-9
    # the implicit form is the library's Lemniscate
    x, y = Lemniscate(2.0, 2.0).evaluate(np.linspace(0, 2 * np.pi, 50)).T
    np.testing.assert_allclose(phi(x, y), 0.0, atol=1e-12)


def test_finder_without_singular_points_returns_an_empty_array():
    phi, grad = implicit_circle(1.0)
    assert find_singular_points(phi, grad, (2, 3, 2, 3)).shape == (0, 2)


# -- the non-singular field ---------------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, 0.9, np.pi, 4.4, -7.0])
def test_non_singular_field_on_the_same_grid_stays_above_the_bound(theta):
    field = GuidingField(Circle(1.0), k=1.0, g=1.0)
    pts = np.stack([_GX.ravel(), _GY.ravel()], axis=-1)  # the whole grid, centre included
    norm = field.norm(pts, theta)
    bound = float(min_norm_bound(field, theta))
    assert bound == pytest.approx(np.sqrt(2.0), rel=1e-14)  # sqrt(1 + r^2)
    assert norm.min() > 0
    assert norm.min() >= bound - 1e-12
    assert norm.min() == pytest.approx(bound, rel=2e-3)  # the grid comes within its spacing
    # at the centre, the ordinary field's singular point, the non-singular field is not zero
    assert field.norm([0.0, 0.0], theta) >= bound


@pytest.mark.parametrize(
    "path, k, g, g_x, direction",
    [
        (Ellipse(2.0, 1.0), [1.0, 1.0], 1.0, 1.0, 1),
        (Ellipse(2.0, 1.0), [3.0, 0.5], 0.4, [2.0, 0.7], -1),
        (Trefoil(dim=2), 2.0, 5.0, 1.0, 1),
        (Lissajous.paper_3d(), [1.0, 2.0, 0.5], 0.8, [1.0, 0.3, 2.0], 1),
    ],
)
def test_min_norm_bound_is_the_infimum(path, k, g, g_x, direction):
    field = GuidingField(path, k=k, g=g, g_x=g_x, direction=direction)
    rng = np.random.default_rng(3)
    for theta in (0.0, 1.3, 2.9, -4.2):
        bound = float(min_norm_bound(field, theta))
        assert bound > 0
        # attained: at the point min_norm_point
        x_star = min_norm_point(field, theta)
        assert field.norm(x_star, theta) == pytest.approx(bound, rel=1e-12)
        # and a lower bound: random points and a numerical minimisation never go below it
        pts = field.path.evaluate(theta) + rng.normal(scale=2.0, size=(2000, path.dim))
        assert field.norm(pts, theta).min() >= bound * (1 - 1e-12)
        res = minimize(lambda x, th=theta: float(field.norm(x, th)) ** 2,
                       field.path.evaluate(theta) + 1.0, method="BFGS", options={"gtol": 1e-10})
        assert np.sqrt(res.fun) == pytest.approx(bound, rel=1e-6)
        # docs/theory.md section 3: where chi_x = 0, chi_theta = s (1 + g sum f_i'^2 / g_xi)
        d = field.path.derivative(theta, 1)
        x0 = field.path.evaluate(theta) + field.sign * d / (field.g_x * field.k)
        chi_x, chi_theta = field.components(x0, theta)
        np.testing.assert_allclose(chi_x, 0.0, atol=1e-12)
        assert chi_theta == pytest.approx(field.sign * (1 + field.g * np.sum(d**2 / field.g_x)))
        assert abs(chi_theta) >= bound


# -- figures ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def figure1():
    return plot_figure1(1.0, 1.0)


def test_plot_figure1_has_four_panels_and_marks_the_singular_point(figure1):
    assert isinstance(figure1, Figure)
    axes = figure1.axes
    assert len(axes) == 4
    assert [isinstance(ax, Axes3D) for ax in axes] == [False, True, False, True]
    ax_c = axes[2]
    markers = [
        line for line in ax_c.get_lines()
        if line.get_marker() == "x" and np.allclose(line.get_xydata(), [[0.0, 0.0]])
    ]
    assert len(markers) == 1
    assert markers[0].get_color() == "red"
    assert "singular point" in markers[0].get_label()
    assert any(t.get_text() == "singular point" for t in ax_c.texts)
    # (c) shades the ordinary field's norm: zero only at the centre of the grid
    (mesh,) = [c for c in ax_c.collections if isinstance(c, QuadMesh)]
    norm = np.asarray(mesh.get_array()).reshape(201, 201)
    assert norm[100, 100] < 1e-12 and np.delete(norm.ravel(), 100 * 201 + 100).min() > 0
    assert mesh.colorbar is not None
    # (b) and (d) draw the helix (x, y) = f(theta), theta along the vertical axis
    for ax in (axes[1], axes[3]):
        helix = ax.get_lines()[0]
        x, y, z = helix.get_data_3d()
        np.testing.assert_allclose(np.stack([x, y], axis=-1), Circle(1.0).evaluate(z),
                                   atol=1e-12)
        assert z.min() == 0.0 and z.max() > 2 * np.pi
        assert ax.get_zlabel() == r"$\theta$ (rad)"
    # (d) has the normalised field arrows
    assert any(type(c).__name__ == "Line3DCollection" for c in axes[3].collections)


def test_plot_figure1_draws_into_a_given_figure():
    fig = Figure()
    assert plot_figure1(2.0, 0.5, fig=fig) is fig
    line = fig.axes[0].get_lines()[0]
    np.testing.assert_allclose(np.hypot(*line.get_data()), 2.0, rtol=1e-12)


@pytest.mark.parametrize(
    "path, theta", [(Ellipse(2.0, 1.0), 0.7), (Lemniscate(2.0, 2.0), -1.0), (Trefoil(dim=2), 3.0)]
)
def test_plot_field_slice_draws_the_path_the_norm_and_a_colourbar(path, theta):
    field = GuidingField(path, k=1.0)
    ax = plot_field_slice(path, field, theta, extent=(-3, 3, -3.5, 3.5))
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "path"]
    np.testing.assert_allclose(line.get_xydata(), path_samples(path, theta)[1], atol=0)
    (star,) = [ln for ln in ax.get_lines() if ln.get_label() == r"$f(\theta)$"]
    np.testing.assert_allclose(star.get_xydata(), [path.evaluate(theta)], rtol=1e-14)
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert mesh.colorbar is not None
    assert "3 components" in mesh.colorbar.ax.get_ylabel()
    # the shading is |chi_P| over all three components, and it is bounded away from zero
    xs, ys = np.linspace(-3, 3, 121), np.linspace(-3.5, 3.5, 121)
    gx, gy = np.meshgrid(xs, ys)
    want = field.norm(np.stack([gx, gy], axis=-1), theta)
    np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(want.shape), want)
    assert want.min() >= float(min_norm_bound(field, theta)) - 1e-12
    assert f"{theta:.3g} rad" in ax.get_title()
    assert ax.get_xlim() == (-3.0, 3.0)


def test_plot_field_slice_of_a_3d_path_cuts_at_f_z():
    path = Lissajous.paper_3d()
    ax = plot_field_slice(path, GuidingField(path), 1.0)
    z = float(path.evaluate(1.0)[2])
    assert f"z = {z:.3g} m" in ax.get_title()
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == "path"]
    np.testing.assert_allclose(line.get_xydata(), path_samples(path, 1.0)[1][:, :2])
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert "4 components" in mesh.colorbar.ax.get_ylabel()


def test_plot_field_slice_refuses_bad_input():
    with pytest.raises(PortraitError, match="both be 2-D or both 3-D"):
        plot_field_slice(Circle(1.0), GuidingField(Lissajous.paper_3d()), 0.0)
    with pytest.raises(PortraitError, match="extent"):
        plot_field_slice(Circle(1.0), GuidingField(Circle(1.0)), 0.0, extent=(1, 0, 0, 1))
    with pytest.raises(PortraitError, match="theta must be finite"):
        plot_field_slice(Circle(1.0), GuidingField(Circle(1.0)), np.nan)


# -- the command line ---------------------------------------------------------------------------
def _capture(monkeypatch):
    """Record the figure `coopgvf field` saves, so as to map its data coordinates to PNG pixels."""
    made = []
    real = portraits.field_portrait

    def spy(*a, **kw):
        out = real(*a, **kw)
        made.append(out[0])
        return out

    monkeypatch.setattr(portraits, "field_portrait", spy)  # the name the command calls
    return made


def _pixels(fig: Figure, ax, points) -> np.ndarray:
    """``(row, col)`` in the saved PNG of data ``points (m, 2)`` of 2-D axes ``ax``."""
    assert fig.dpi == DPI  # saved at the figure's own dpi: display pixels are PNG pixels
    height = fig.get_size_inches()[1] * DPI
    xy = ax.transData.transform(points)
    return np.column_stack([np.round(height - xy[:, 1]), np.round(xy[:, 0])]).astype(int)


def _near(img, rc, r=3):
    return img[rc[0] - r: rc[0] + r + 1, rc[1] - r: rc[1] + r + 1, :3].reshape(-1, 3)


@pytest.mark.slow
def test_cli_writes_figure1_with_the_circle_drawn(tmp_path, monkeypatch, capsys):
    made = _capture(monkeypatch)
    out = tmp_path / "deep" / "fig1.png"
    assert field_command.run(_args("figure1", out)) == 0
    assert str(out) in capsys.readouterr().out
    img = mpimg.imread(out)
    (fig,) = made
    w, h = fig.get_size_inches() * DPI
    assert img.shape == (round(h), round(w), 4)
    ax_a = fig.axes[0]
    t = np.linspace(0, 2 * np.pi, 9)[:-1] + 0.2
    for rc in _pixels(fig, ax_a, Circle(1.0).evaluate(t)):
        near = _near(img, rc)
        assert np.any(np.abs(near - 1.0).max(axis=1) > 0.3)  # not white
        assert np.any(np.abs(near - RED).max(axis=1) < 0.12)  # the path's red
    # and a point off the path (no grid line) is white, not red: the mapping is right
    (rc,) = _pixels(fig, ax_a, [[0.27, 0.33]])
    assert np.all(np.abs(_near(img, rc) - RED).max(axis=1) > 0.3)
    assert np.allclose(_near(img, rc, 1), 1.0)


@pytest.mark.slow
def test_cli_writes_a_slice_with_the_path_drawn(tmp_path, monkeypatch):
    made = _capture(monkeypatch)
    out = tmp_path / "lem.png"
    assert field_command.run(_args("lemniscate", out, theta=0.7)) == 0
    img = mpimg.imread(out)
    (fig,) = made
    assert img.shape == (6 * DPI, 14 * DPI, 4)
    ax = fig.axes[0]
    assert "0.7 rad" in ax.get_title()
    path = Lemniscate(2.0, 2.0)
    for rc in _pixels(fig, ax, path.evaluate(np.array([1.9, 2.6, 3.5, 4.2, 5.3]))):
        assert np.any(np.abs(_near(img, rc) - RED).max(axis=1) < 0.12)
    # the norm panel beside it: theta on the x axis, the field bounded away from zero
    ax_n = fig.axes[2] if fig.axes[1].get_label() == "<colorbar>" else fig.axes[1]
    assert ax_n.get_xlabel() == r"$\theta$ (rad)"
    bound = next(ln for ln in ax_n.get_lines() if "analytic" in ln.get_label())
    assert np.min(bound.get_ydata()) > 1.0


@pytest.mark.slow
def test_cli_default_output_and_scenario_file(tmp_path, monkeypatch):
    made = _capture(monkeypatch)
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "mine.toml"
    scenario.write_text(builtin_text("paper-2d").replace('name = "paper-2d"', 'name = "mine"'))
    assert main(["field", str(scenario), "--theta", "1.0", "--set", "field.g=0.5"]) == 0
    written = tmp_path / "out" / "field-mine.png"
    assert mpimg.imread(written).shape == (6 * DPI, 14 * DPI, 4)
    (fig,) = made
    assert "scenario mine (Ellipse path, 2-D)" in fig.get_suptitle()
    assert "g = 0.5" in fig.get_suptitle()  # the override reached the field
    assert r"$\theta$ = 1 rad" in fig.axes[0].get_title()
    # no leftovers; the manifest beside the image records that coopgvf wrote it
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [".coopgvf-manifest.json",
                                                                    "field-mine.png"]


def test_cli_bad_source_raises_with_the_allowed_names(capsys):
    with pytest.raises(CoopGVFError, match=r"unknown source 'square'.*paper-2d.*lemniscate"):
        field_command.run(_args("square"))
    assert main(["field", "square"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("coopgvf: error: unknown source 'square'") and "\n" not in err


@pytest.mark.parametrize(
    "source, overrides, out, match",
    [
        ("circle", ["speed=2"], None, "a circle path takes --set radius, k, g"),
        ("ellipse", ["a=big"], None, "a must be a number"),
        ("ellipse", ["b=-1"], None, "b must be a finite number > 0"),
        ("circle", [], "fig.nope", "must end in one of"),
        ("paper-2d", ["field.nope=1"], None, "nope"),
    ],
)
def test_cli_refuses_bad_values(tmp_path, source, overrides, out, match):
    with pytest.raises(CoopGVFError, match=match):
        field_command.run(_args(source, None if out is None else tmp_path / out,
                                overrides=overrides))
    assert not list(tmp_path.iterdir())
