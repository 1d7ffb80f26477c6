"""Outputs that scale: derived quantities in blocks, the results file's encoding and checksums,
the float32 option, and a summary.json bounded in size for any number of agents."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopgvf.coordination import Formation
from coopgvf.derived import blocks, edge_error_series, field_series
from coopgvf.field import GuidingField
from coopgvf.paths import TrigPath
from coopgvf.rotations import body_to_inertial_zyx
from coopgvf.transforms import CallableTransform, Rigid2D, Rigid3D

# -- derived quantities against a straightforward reference ---------------------------------


def reference_trig(path: TrigPath, theta, order: int):
    """The closed form term by term on full ``(..., n, K)`` arrays (the formula of the docs)."""
    arg = theta[..., None, None] * path._freq + (path._phase + order * np.pi / 2)
    terms = np.sum(path._amp * path._freq**order * np.cos(arg), axis=-1)
    if order == 0:
        return path._offset + path._slope * theta[..., None] + terms
    return terms + (path._slope if order == 1 else 0.0)


def reference_derived(field: GuidingField, kind: str, t, zeta, x, theta):
    """Positions in {P}, path errors and field norms, time by time and agent by agent."""
    n_t = x.shape[0]
    x_p = np.empty_like(x)
    for k in range(n_t):
        if kind == "rigid2d":
            c, s = np.cos(zeta[k, 2]), np.sin(zeta[k, 2])
            rot = np.array([[c, -s], [s, c]])
            x_p[k] = (x[k] - zeta[k, :2]) @ rot
        elif kind == "rigid3d":
            x_p[k] = (x[k] - zeta[k, :3]) @ body_to_inertial_zyx(zeta[k, 3:])
        else:
            x_p[k] = x[k] * (1.0 + 0.1 * t[k])
    f = reference_trig(field.path, theta, 0)
    d1 = reference_trig(field.path, theta, 1)
    phi = x_p - f
    err = np.sqrt(np.sum(phi**2, axis=-1))
    chi_x = field.sign * d1 - field.g_x * field.k * phi
    chi_t = field.sign + field.g * np.sum(field.k * phi * d1, axis=-1)
    norm = np.sqrt(np.sum(chi_x**2, axis=-1) + chi_t**2)
    return x_p, err, norm


def _close(a, b, scale) -> None:
    """Equal to 1e-12 relative, or to 1e-12 of the magnitudes involved (round-off near 0)."""
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


@st.composite
def derived_cases(draw):
    n = draw(st.sampled_from([2, 3]))
    n_terms = draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    amp = rng.uniform(-3, 3, (n, n_terms)) * (rng.random((n, n_terms)) > 0.2)
    freq = rng.choice([0.0, 0.5, 1.0, 2.0, 3.0, 1.7], (n, n_terms))
    path = TrigPath(rng.uniform(-1, 1, n), rng.uniform(-1, 1, n) * (rng.random(n) > 0.5),
                    amp, freq, rng.uniform(-np.pi, np.pi, (n, n_terms)))
    field = GuidingField(path, k=rng.uniform(0.2, 3, n), g=rng.uniform(0.1, 2),
                         g_x=rng.uniform(0.5, 2, n), direction=int(rng.choice([-1, 1])))
    kind = draw(st.sampled_from(["rigid", "callable"]))
    kind = f"rigid{n}d" if kind == "rigid" else kind
    n_t, n_agents = draw(st.integers(1, 9)), draw(st.integers(1, 40))
    t = np.sort(rng.uniform(0, 30, n_t))
    m = 3 if n == 2 else 6
    zeta = rng.uniform(-5, 5, (n_t, m))
    x = rng.uniform(-10, 10, (n_t, n_agents, n))
    theta = rng.uniform(-50, 50, (n_t, n_agents))
    block = draw(st.sampled_from([1, 3, 7, 16, 1 << 14]))
    return field, kind, t, zeta, x, theta, block


def _transform(kind: str, n: int):
    if kind == "rigid2d":
        return Rigid2D()
    if kind == "rigid3d":
        return Rigid3D()
    return CallableTransform(lambda x, z, t: x * (1.0 + 0.1 * t), dim=n,
                             zeta_names=[f"z{i}" for i in range(3 if n == 2 else 6)])


@settings(max_examples=60, deadline=None)
@given(derived_cases())
def test_blocked_derived_quantities_equal_the_reference(case):
    field, kind, t, zeta, x, theta, block = case
    x_p, err, norm = field_series(field, _transform(kind, x.shape[-1]), t, zeta, x, theta,
                                  block=block)
    ref_xp, ref_err, ref_norm = reference_derived(field, kind, t, zeta, x, theta)
    scale = 1.0 + np.max(np.abs(x)) + np.max(np.abs(zeta)) + np.sum(np.abs(field.path._amp))
    _close(x_p, ref_xp, scale)
    _close(err, ref_err, scale)
    _close(norm, ref_norm, scale * (1 + np.max(field.k)) * (1 + np.max(np.abs(field.path._freq))))


@settings(max_examples=40, deadline=None)
@given(derived_cases())
def test_closed_form_path_equals_the_term_by_term_formula(case):
    path, theta = case[0].path, case[5]
    scale = 1.0 + np.sum(np.abs(path._amp)) + np.max(np.abs(path._offset))
    for order in range(4):
        w = 1.0 + np.max(np.abs(path._freq)) ** order
        _close(path.derivative(theta, order), reference_trig(path, theta, order),
               scale * w * (1 + np.max(np.abs(theta))))
    together = path.evaluate_with_derivatives(theta, 2)
    for order, value in enumerate(together):  # the same numbers as one order at a time
        np.testing.assert_array_equal(value, path.derivative(theta, order))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 30), st.integers(2, 30), st.sampled_from([1, 2, 5, 64]),
       st.integers(0, 2**32 - 1))
def test_blocked_edge_errors_equal_the_reference(n_t, n_agents, block, seed):
    rng = np.random.default_rng(seed)
    order = rng.permutation(n_agents) + 1  # a random spanning chain, then random chords
    chosen = [(int(order[k]), int(order[k + 1])) for k in range(n_agents - 1)]
    for i, j in rng.integers(1, n_agents + 1, (5, 2)).tolist():
        if i != j and (i, j) not in chosen and (j, i) not in chosen:
            chosen.append((i, j))
    potential = rng.uniform(-1, 1, n_agents)  # offsets that add up to 0 around any cycle
    form = Formation(n_agents, chosen, [potential[i - 1] - potential[j - 1] for i, j in chosen])
    theta = rng.uniform(-20, 20, (n_t, n_agents))
    ref = np.array([[theta[k, i - 1] - theta[k, j - 1] - d
                     for (i, j), d in zip(chosen, form.offsets, strict=True)]
                    for k in range(n_t)])
    np.testing.assert_array_equal(edge_error_series(form, theta, block=block), ref)


@given(st.integers(0, 50), st.integers(0, 50), st.integers(1, 100))
def test_blocks_cover_every_entry_once(n_t, n, size):
    seen = np.zeros((n_t, n), dtype=int)
    for rows, cols in blocks(n_t, n, size):
        assert (rows.stop - rows.start) * (cols.stop - cols.start) <= size
        seen[rows, cols] += 1
    assert np.all(seen == 1)


def test_build_result_uses_the_blocks_and_threads_give_the_same_numbers(monkeypatch):
    """A run large enough for several threads equals the one-thread computation exactly."""
    from coopgvf.scenario import load_scenario
    from coopgvf.simulation import simulate

    sc = load_scenario("ring-2d", ["ring.agents=400", "t_end=4", "solver.method=rk4",
                                   "solver.step=0.01", "solver.output_interval=0.01"])
    monkeypatch.setenv("COOPGVF_THREADS", "3")
    many = simulate(sc.build_system(), **sc.simulate_kwargs())
    monkeypatch.setenv("COOPGVF_THREADS", "1")
    one = simulate(sc.build_system(), **sc.simulate_kwargs())
    for name in ("position_moving", "path_error", "field_norm", "coordination_error"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))
    sys_ = sc.build_system()
    zeta, x, theta = sys_.split(np.concatenate(
        [many.target_state, many.position.reshape(len(many.t), -1), many.theta], axis=1))
    ref_xp, ref_err, ref_norm = reference_derived(sys_.field, "rigid2d", many.t, zeta, x, theta)
    _close(many.position_moving, ref_xp, 10.0)
    _close(many.path_error, ref_err, 10.0)
    _close(many.field_norm, ref_norm, 10.0)


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])
