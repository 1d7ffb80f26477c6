"""The safety filter (coopgvf.model.avoidance, _avoid.h): the exact program, the grid, the two
engines, the invariants of issue 24 on seeded hostile starts, and the scenario section."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import coopgvf.model.compiled as core
from coopgvf import Circle, GuidingField, Static
from coopgvf.engine.compiled_rk4 import FastRK4
from coopgvf.engine.simulate import simulate
from coopgvf.engine.solvers import RK4
from coopgvf.engine.system import CooperativeSystem
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.model.avoidance import Avoidance, Obstacle, neighbour_pairs, solve_qp
from coopgvf.model.avoidance.qp import CHANGED, INFEASIBLE, UNCHANGED
from coopgvf.model.paths import Line
from coopgvf.model.vehicles import FixedWingModel, IntegratorModel, UnicycleModel
from coopgvf.scenario import load_scenario

needs_core = pytest.mark.skipif(not core.available(), reason="the compiled core is not built")


# ----------------------------------------------------------------------------- the program
@settings(max_examples=80, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([2, 3]), m=st.integers(1, 6),
       ball=st.booleans())
def test_the_program_is_solved_exactly(seed, n, m, ball):
    """Against SLSQP on random feasible programs: the same least cost (to 1e-6), feasible."""
    rng = np.random.default_rng(seed)
    u0 = rng.normal(size=n) * 2
    A = rng.normal(size=(m, n))
    x_feasible = rng.normal(size=n) * 0.3
    b = A @ x_feasible - rng.uniform(0, 1, size=m)  # x_feasible meets every row
    radius = 1.0 + float(np.linalg.norm(x_feasible)) if ball else math.inf
    u, status = solve_qp(u0, A, b, radius)
    assert status in (UNCHANGED, CHANGED)
    assert np.all(A @ u >= b - 1e-8) and np.linalg.norm(u) <= radius * (1 + 1e-8)
    cons = [{"type": "ineq", "fun": lambda v: A @ v - b}]
    if ball:
        cons.append({"type": "ineq", "fun": lambda v: radius**2 - v @ v})
    ref = min((minimize(lambda v: np.sum((v - u0) ** 2), x0, constraints=cons, method="SLSQP",
                        options={"ftol": 1e-14, "maxiter": 500})
               for x0 in (x_feasible, u0, np.zeros(n))), key=lambda r: r.fun if r.success and
              np.all(A @ r.x >= b - 1e-7) else np.inf)
    assert np.sum((u - u0) ** 2) <= ref.fun + 1e-6
    if np.all(A @ u0 >= b) and np.linalg.norm(u0) <= radius:
        assert status == UNCHANGED and np.array_equal(u, u0)


def test_an_infeasible_program_falls_back_within_the_bounds():
    # two barriers that cannot both hold, within the speed bound 1: the least worst violation
    A = np.array([[1.0, 0.0], [-1.0, 0.0]])
    b = np.array([0.5, 0.5])
    u, status = solve_qp(np.array([0.3, 0.2]), A, b, radius=1.0)
    assert status == INFEASIBLE
    assert np.linalg.norm(u) <= 1.0 + 1e-12
    assert np.max(b - A @ u) == pytest.approx(0.5)
    # a zero row with b > 0 (two agents at one point) cannot be met
    u, status = solve_qp(np.array([1.0, 0.0]), np.zeros((1, 2)), np.array([1.0]))
    assert status == INFEASIBLE


# ----------------------------------------------------------------------------- the grid
@settings(max_examples=60, deadline=None, database=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([2, 3]), count=st.integers(1, 120),
       spread=st.sampled_from([0.5, 3.0, 1e6]))
def test_the_grid_finds_every_pair_closer_than_the_radius(seed, n, count, spread):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, n)) * spread
    p[: count // 3] = p[0] + rng.normal(size=(count // 3, n)) * 0.2  # a dense cluster
    r = 0.4
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    want = np.argwhere((d < r) & ~np.eye(count, dtype=bool))
    got = neighbour_pairs(p, r)
    assert np.array_equal(got, want)


@needs_core
def test_the_compiled_grid_equals_the_numpy_one_at_random_states():
    rng = np.random.default_rng(24)
    for trial in range(20):
        n = 2 + trial % 2
        p = rng.normal(size=(int(rng.integers(1, 1000)), n)) * rng.choice([0.3, 5.0, 1e7])
        r = float(rng.choice([0.05, 0.5, 2.0]))
        assert np.array_equal(core.neighbour_pairs_compiled(p, r), neighbour_pairs(p, r))


def test_the_avoid_header_layouts_are_mirrored():
    text = Path(core.__file__).with_name("_avoid.h").read_text()
    enums = dict(re.findall(r"enum (cg_\w+) \{([^}]*)\}", text))
    for name, (mirror, prefix) in core.AVOID_MIRRORS.items():
        values = {k: int(v) for k, v in re.findall(r"(CG_\w+) = (\d+)", enums[name])}
        assert values == {prefix + k: v for k, v in mirror.members().items()}, name
    from coopgvf.model.avoidance import barriers, grid, qp

    assert float(re.search(r"#define CG_QP_TOL (\S+)", text).group(1)) == qp.TOL
    assert int(re.search(r"#define CG_HARD_ROWS (\d+)", text).group(1)) == barriers.HARD_ROWS
    assert float(re.search(r"#define CG_CELL_LIMIT (\S+)", text).group(1)) == grid.CELL_LIMIT
    muls = re.search(r"cg_hash_mul\[3\] = \{(\d+)u, (\d+)u, (\d+)u\}", text).groups()
    assert tuple(int(v) for v in muls) == grid.HASH


# ----------------------------------------------------------------------------- the engines
def _line_pair(avoidance, vehicles=None, headings=None, dim=2):
    """Two agents at mirror points of the line y = 0 with one theta: head-on onto one point."""
    if dim == 2:
        x = [[0.0, 1.2], [0.1, -1.2], [2.0, 0.4], [2.05, -0.4]]
        path, target = Line([0.0, 0.0], [1.0, 0.0]), Static([0.0, 0.0])
    else:
        x = [[0.0, 1.2, 0.3], [0.1, -1.2, -0.2], [2.0, 0.4, 0.5], [2.05, -0.4, -0.6]]
        path, target = Line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]), Static([0.0, 0.0, 0.0])
    kw = dict(positions=x, thetas=[0.0, 0.0, 2.0, 2.0], avoidance=avoidance)
    if vehicles is None:
        return CooperativeSystem(GuidingField(path), target, **kw)
    return VehicleSystem(GuidingField(path), target, vehicles=vehicles, headings=headings, **kw)


def _ellipse_unicycles(avoidance):
    from coopgvf import Ellipse, Unicycle

    return VehicleSystem(GuidingField(Ellipse(2.0, 1.0)),
                         Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
                         positions=[[2.0, 1.0], [1.0, -2.0], [-1.0, 1.5]], thetas=[0, 0, 0],
                         vehicles=UnicycleModel(v_max=4.0, turn_rate_max=8.0),
                         avoidance=avoidance)


CASES = {
    "integrators 2-D": lambda av: _line_pair(av),
    "integrators 3-D": lambda av: _line_pair(av, dim=3),
    "limited integrators": lambda av: _line_pair(av, vehicles=IntegratorModel(v_max=1.2)),
    "unicycles, moving obstacle": lambda av: _ellipse_unicycles(Avoidance(
        0.3, 2.0, obstacles=[Obstacle((0.0, 1.0), 0.2, "moving"),
                             Obstacle((1.0, 1.0), 0.1)])),
}


@needs_core
@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_engine_equals_the_numpy_engine(case):
    runs = []
    for engine in ("numpy", "compiled"):
        sys_ = CASES[case](Avoidance(0.5, 2.0))
        runs.append(simulate(sys_, 2.0, RK4(0.01, engine=engine), output_interval=0.05))
    assert runs[1].attrs["filter_changed_fraction"] > 0.05  # the filter did act
    np.testing.assert_allclose(runs[1].position, runs[0].position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs[1].theta, runs[0].theta, rtol=0, atol=1e-9)


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_with_no_barrier_active_the_run_is_todays(engine):
    """A separation no pair comes near: the filter never acts and the run is the one without
    [avoidance] to 1e-12."""
    if engine == "compiled" and not core.available():
        pytest.skip("the compiled core is not built")
    t_end = 1.0 if engine == "numpy" else 4.0
    base = load_scenario("paper-2d-unicycle", ["solver.method=rk4", "solver.step=0.01",
                                               f"t_end={t_end}"])
    with_av = load_scenario("paper-2d-unicycle", ["solver.method=rk4", "solver.step=0.01",
                                                  f"t_end={t_end}", "avoidance.separation=1e-3"])
    r0 = simulate(base.build_system(), t_end, RK4(0.01, engine=engine), output_interval=0.1)
    r1 = simulate(with_av.build_system(), t_end, RK4(0.01, engine=engine), output_interval=0.1)
    assert r1.attrs["filter_changed_fraction"] == 0.0
    np.testing.assert_allclose(r1.position, r0.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r1.theta, r0.theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r1.extra["heading"][1], r0.extra["heading"][1], rtol=0, atol=1e-12)


def test_fixed_wing_agents_are_refused():
    from coopgvf.model.paths import Helix

    with pytest.raises(CoopGVFError, match="fixed-wing"):
        VehicleSystem(GuidingField(Helix(50.0, 5.0)), Static([0.0, 0.0, 0.0]),
                      positions=[[60.0, 0.0, 0.0]], thetas=[0.0],
                      vehicles=FixedWingModel(), avoidance=Avoidance(5.0, 1.0))


# ----------------------------------------------------------------------------- the invariants
#: What the distance may lose to the RK4 discretisation of dh/dt >= -gamma h, in separations.
TOLERANCE = 1e-3


def _hostile(seed: int, unicycle: bool):
    """A seeded hostile start: head-on swaps, crossings, agents within each other's sensing
    radius and an obstacle on the path (every initial distance at least the separation)."""
    rng = np.random.default_rng(seed)
    D = 0.4
    kind = seed % 4
    if kind == 0:  # head-on pairs onto one point of the line (mirror starts, one theta)
        x = [[0.0, 1.0], [0.0, -1.0], [1.5, 0.6], [1.5, -0.6]]
    elif kind == 1:  # crossings: from the four sides towards the centre of the circle
        x = [[-3.0, 0.1], [3.0, -0.1], [0.1, -3.0], [-0.1, 3.0]]
    elif kind == 2:  # a packed cluster, every agent inside the others' sensing radius
        x = [[2.0, 0.0], [2.0 + 1.05 * D, 0.0], [2.0, 1.05 * D], [2.0 + 1.05 * D, 1.05 * D]]
    else:  # an obstacle on the path ahead of a queue of agents
        x = [[1.0, 0.2], [1.0 - 1.1 * D, 0.0], [1.0, -1.1 * D], [1.0 - 2.2 * D, 0.3]]
    x = np.array(x) + rng.normal(size=(4, 2)) * 0.02
    thetas = rng.uniform(-0.2, 0.2, size=4)
    path = Line([0.0, 0.0], [1.0, 0.0]) if kind in (0, 3) else Circle(2.0)
    if kind == 1:
        thetas = np.array([0.0, np.pi, np.pi / 2, -np.pi / 2]) + thetas
    obstacles = [Obstacle((2.5, 0.0), 0.3)] if kind == 3 else []
    # the starts must be safe: on the points a unicycle steers, too
    av = Avoidance(D, 2.0, obstacles=obstacles)
    vehicles, headings = None, None
    look = 0.0
    if unicycle:
        vehicles = UnicycleModel(v_max=2.0, turn_rate_max=6.0)
        headings = rng.uniform(-np.pi, np.pi, size=4)
        look = av.lookahead
    centre = x.mean(axis=0)
    for _ in range(200):  # spread the start about its centre until every (point) pair is clear
        p = x.copy()
        if unicycle:
            p = x + look * np.stack([np.cos(headings), np.sin(headings)], axis=1)
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + 9 * np.eye(4)
        if d.min() >= 1.01 * (D + 2 * look):
            break
        x = centre + 1.02 * (x - centre)
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + 9 * np.eye(4)
    assert d.min() >= D
    kw = dict(positions=x, thetas=thetas, avoidance=av)
    target = Static([0.0, 0.0])
    if vehicles is None:
        return CooperativeSystem(GuidingField(path), target, **kw), av
    return VehicleSystem(GuidingField(path), target, vehicles=vehicles, headings=headings,
                         **kw), av


@needs_core
@pytest.mark.slow
@pytest.mark.parametrize("unicycle", [False, True], ids=["integrators", "unicycles"])
def test_hostile_starts_keep_the_separation_at_every_step(unicycle):
    """100 seeded hostile starts per vehicle model (200 in all), every RK4 step recorded
    (output interval = step): the least distance stays >= separation (1 - TOLERANCE) and the
    least clearance >= separation / 2 (1 - TOLERANCE)."""
    worst = np.inf
    for seed in range(100):
        sys_, av = _hostile(seed, unicycle)
        # the compiled engine itself, every step a sample (without the result's per-sample
        # series, which the numpy code computes)
        ((ts, ys, status, message, _),) = FastRK4([sys_]).run(3.0, 0.01, 1)
        assert status == "success", (seed, message)
        assert len(ts) == 301
        x = sys_.split(ys)[1]
        d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=3) + 1e9 * np.eye(4)
        least = float(d.min())
        assert least >= av.separation * (1 - TOLERANCE), seed
        if av.obstacles:
            clear = np.linalg.norm(x - np.array([2.5, 0.0]), axis=2) - 0.3
            assert clear.min() >= 0.5 * av.separation * (1 - TOLERANCE), seed
        worst = min(worst, least / av.separation)
    assert worst < 1.3  # the starts are hostile: some pair is pushed near the separation


def _with_and_without(name: str, *overrides: str):
    """The built-in ``name`` run with its [avoidance] and with the section removed."""
    import dataclasses

    sc = load_scenario(name, list(overrides))
    out = []
    for keep in (True, False):
        sys_ = sc.build_system()
        if not keep:
            sys_ = dataclasses.replace(sys_, avoidance=None)
        out.append(simulate(sys_, **sc.simulate_kwargs()))
    return out


@needs_core
@pytest.mark.slow
def test_the_errors_converge_after_the_conflicts_clear():
    """crossing-2d: its pairs come within 0.43 m without the filter and keep 0.5 m with it,
    and the path and coordination errors still settle (below 1e-2 within 15 s, as without)."""
    with_av, without = _with_and_without("crossing-2d", "solver.output_interval=0.05")
    assert with_av.attrs["min_distance"] >= 0.5 * (1 - TOLERANCE)
    assert min(np.min(np.linalg.norm(x[:, None] - x[None], axis=2) + 9 * np.eye(4))
               for x in without.position) < 0.45
    assert with_av.attrs["filter_changed_fraction"] > 0.01
    for r in (with_av, without):
        assert r.settling_time(1e-2) is not None and r.settling_time(1e-2) < 15.0
        ce = np.abs(r.coordination_error)
        assert np.max(ce[-1]) < 0.02 * np.max(ce[0])


# ----------------------------------------------------------------------------- the scenario
def test_the_scenario_section_is_validated():
    sc = load_scenario("crossing-2d")
    av = sc.build_system().avoidance
    assert (av.separation, av.gamma, av.sensing_radius) == (0.5, 2.0, 0.9)
    default = load_scenario("obstacle-2d").build_system().avoidance
    assert default.sensing_radius == pytest.approx(3 * 0.3)  # SENSING_FACTOR separations
    for override, message in [
        ("avoidance.separation=-1", r"avoidance\.separation"),
        ("avoidance.gamma=0", r"avoidance\.gamma"),
        ("avoidance.sensing_radius=0.2", "sensing_radius must be larger than separation"),
        ("avoidance.obstacles=[{center=[1.0], radius=1.0}]", r"avoidance\.obstacles\.0\.center"),
        ("avoidance.obstacles=[{center=[1.0, 2.0], radius=1.0, frame='body'}]", "frame"),
        ("avoidance.seperation=1", "separation"),
    ]:
        with pytest.raises(ScenarioError, match=message):
            load_scenario("crossing-2d", [override])
    with pytest.raises(ScenarioError, match="fixed-wing"):
        load_scenario("paper-3d-fixed-wing", ["avoidance.separation=5"])
