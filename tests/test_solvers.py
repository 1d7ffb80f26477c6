"""The solver objects and the engine contract of coopgvf.engine.solvers, point by point, for every
engine (numpy RK4, compiled RK4, adaptive)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import paper2d_system
from coopgvf import Aircraft, Circle, CooperativeSystem, GuidingField, Helix, Static, Unicycle
from coopgvf.engine.simulate import simulate, with_time_limit
from coopgvf.engine.solvers import (
    ADAPTIVE_METHODS,
    METHODS,
    RK4,
    Adaptive,
    SolverOptionError,
    make_solver,
    output_times,
)
from coopgvf.errors import SimulationError
from coopgvf.scenario import SolverSpec

ENGINES = {
    "numpy-rk4": RK4(0.01, "numpy"),
    "compiled-rk4": RK4(0.01, "compiled"),
    "adaptive": Adaptive("DOP853", rtol=1e-8, atol=1e-10),
}
engines = pytest.mark.parametrize("solver", list(ENGINES.values()), ids=list(ENGINES))


# -- the solver objects --------------------------------------------------------------------
@pytest.mark.parametrize(
    ("make", "option", "match"),
    [
        (lambda: RK4(0.0), "step", "step must be a finite number > 0 (seconds), got 0.0"),
        (lambda: RK4(math.inf), "step", "got inf"),
        (lambda: RK4("0.01"), "step", "got '0.01'"),
        (lambda: RK4(True), "step", "got True"),
        (lambda: RK4(0.01, "gpu"), "engine", "engine must be one of 'auto', 'compiled'"),
        (lambda: Adaptive("euler"), "method", "unknown method 'euler'; use one of RK23"),
        (lambda: Adaptive("rk4"), "method", "unknown method 'rk4'"),
        (lambda: Adaptive(rtol=-1.0), "rtol", "rtol must be a finite number > 0, got -1.0"),
        (lambda: Adaptive(atol=math.nan), "atol", "atol must be a finite number > 0, got nan"),
        (lambda: Adaptive(max_step=0.0), "max_step", "max_step must be a number > 0"),
        (lambda: make_solver("rk4"), "step", "method 'rk4' needs a step"),
        (lambda: make_solver("RK5"), "method", "unknown method 'RK5'"),
    ],
)
def test_solver_options_are_refused_at_construction_naming_them(make, option, match):
    with pytest.raises(SolverOptionError, match=match.replace("(", r"\(").replace(")", r"\)")) as e:
        make()
    assert e.value.option == option and isinstance(e.value, SimulationError)


def test_solver_objects_are_frozen_and_normalise_the_method_name():
    solver = Adaptive("dop853")
    assert solver.method == "DOP853" and solver == Adaptive()
    with pytest.raises(AttributeError):
        solver.rtol = 1.0  # type: ignore[misc]
    assert make_solver("RK4", step=0.01) == RK4(0.01) and RK4(0.01).method == "rk4"
    assert METHODS == (*ADAPTIVE_METHODS, "rk4")


def test_the_scenario_solver_section_builds_the_same_objects():
    assert SolverSpec().build() == Adaptive()
    assert SolverSpec(method="RK45", rtol=1e-6, atol=1e-8).build() == Adaptive("RK45", 1e-6, 1e-8)
    assert SolverSpec(method="rk4", step=0.02).build() == RK4(0.02)
    with pytest.raises(SolverOptionError, match="needs a step"):
        SolverSpec(method="rk4").build()


def test_option_keywords_give_the_same_run_as_the_solver_object():
    system = paper2d_system()
    a = simulate(system, 1.0, RK4(0.01), output_interval=0.1)
    b = simulate(system, 1.0, method="rk4", step=0.01, output_interval=0.1)
    np.testing.assert_array_equal(a.position, b.position)
    c = simulate(system, 1.0, Adaptive(rtol=1e-8, atol=1e-10))
    d = simulate(system, 1.0, rtol=1e-8, atol=1e-10)
    np.testing.assert_array_equal(c.position, d.position)
    assert (a.method, c.method) == ("rk4", "DOP853")
    with pytest.raises(SimulationError, match="either as solver= or as options, not both"):
        simulate(system, 1.0, RK4(0.01), step=0.01)
    with pytest.raises(SimulationError, match="solver must be an RK4 or Adaptive object"):
        simulate(system, 1.0, "rk4")  # type: ignore[arg-type]


# -- the contract, point by point ----------------------------------------------------------
@engines
def test_1_2_3_output_times_states_and_success(solver):
    """Points 1-3: the states at output_times(t_end, interval), y[0] the initial state, and
    success exactly when t_end was reached."""
    system = paper2d_system()
    run = solver.integrate(system, 1.0, 0.1)
    want = output_times(1.0, 0.1)
    assert run.status == "success" and run.message == "the run reached t_end"
    np.testing.assert_allclose(run.t, want, rtol=0, atol=1e-12)
    assert run.t[-1] == pytest.approx(1.0, abs=1e-12)
    assert run.y.shape == (len(want), system.state_size)
    np.testing.assert_array_equal(run.y[0], system.initial_state())


@engines
def test_4_a_blow_up_fails_naming_the_agent_and_keeps_the_samples_before(solver):
    """Point 4: agent 2, far off the path with a large gain, overflows; agent 1 does not."""
    system = CooperativeSystem(GuidingField(Circle(1.0), k=1e10), Static([0.0, 0.0]),
                               positions=[[1.0, 0.0], [1e300, 0.0]], thetas=[0.0, 0.0])
    run = solver.integrate(system, 1.0, 0.1)
    assert run.status == "failed" and "non-finite" in run.message
    assert "t = " in run.message and "(agent 2)" in run.message
    assert len(run.t) >= 1 and np.all(np.isfinite(run.y))


@engines
def test_4_a_target_that_stops_being_finite_is_named(solver):
    system = paper2d_system(kinematics=Unicycle([0, 0], 0.0, "sqrt(1 - t)", 0.0))
    run = solver.integrate(system, 2.0, 0.1)
    assert run.status == "failed" and "non-finite" in run.message and "t = " in run.message
    assert "the target" in run.message
    assert run.t[-1] <= 1.0 + 1e-9 and np.all(np.isfinite(run.y))


@engines
def test_5_library_errors_end_the_run_with_the_time(solver):
    """Point 5: the pitch reaching pi/2 (an error of the kinematics) stops every engine."""
    system = CooperativeSystem(GuidingField(Helix()),
                               Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0]),
                               [[1.0, 0.0, 0.0]], [0.0])
    run = solver.integrate(system, 3.0, 0.1)
    assert run.status == "failed" and "pitch" in run.message and "t = " in run.message
    assert 1.2 < run.t[-1] < math.pi / 2


@engines
def test_5_the_time_limit_is_a_library_error_raised_by_progress(solver):
    run = solver.integrate(paper2d_system(), 1.0, 0.1, progress=with_time_limit(None, 1e-9))
    assert run.status == "failed" and run.message.startswith("over the time limit of 1e-09 s")
    assert len(run.t) >= 1


@engines
def test_6_ctrl_c_ends_the_run_interrupted_with_the_samples_so_far(solver):
    def progress(t: float) -> None:
        if t >= 0.5:
            raise KeyboardInterrupt

    run = solver.integrate(paper2d_system(), 1.0, 0.1, progress=progress)
    assert run.status == "interrupted"
    assert run.message == f"interrupted by the user at t = {run.t[-1]:.6g} s"
    assert 0.0 < run.t[-1] <= 0.7 and len(run.y) == len(run.t)


@engines
def test_7_progress_is_called_non_decreasing_up_to_the_last_time(solver):
    seen: list[float] = []
    run = solver.integrate(paper2d_system(), 1.0, 0.1, progress=seen.append)
    assert len(seen) >= 5 and all(b >= a for a, b in zip(seen, seen[1:], strict=False))
    assert seen[-1] == pytest.approx(run.t[-1], abs=1e-12)


class _Recorder:
    """Hooks that change nothing: the system's own rhs, and k1 evaluated through the
    counted rhs they are handed."""

    def __init__(self, system, give_k1: bool):
        self.rhs = system.rhs
        self.give_k1 = give_k1
        self.calls: list[tuple[int, float]] = []

    def before_step(self, s, t, y, rhs):
        self.calls.append((s, t))
        return rhs(t, y) if self.give_k1 else None


@pytest.mark.parametrize("give_k1", [False, True])
def test_8_9_the_numpy_engine_calls_the_hooks_at_every_step_boundary(give_k1):
    system = paper2d_system()
    plain = RK4(0.01, "numpy").integrate(system, 1.0, 0.1)
    hooks = _Recorder(system, give_k1)
    run = RK4(0.01, "numpy").integrate(system, 1.0, 0.1, hooks=hooks)
    np.testing.assert_array_equal(run.y, plain.y)
    assert [s for s, _ in hooks.calls] == list(range(100))
    np.testing.assert_allclose([t for _, t in hooks.calls], np.arange(100) * 0.01, atol=1e-12)
    assert run.nfev == plain.nfev == 400  # k1 from the hook is counted once, as the step's
    # "auto" runs on numpy when hooks are given: the same numbers
    auto = RK4(0.01).integrate(system, 1.0, 0.1, hooks=_Recorder(system, give_k1))
    np.testing.assert_array_equal(auto.y, plain.y)


@pytest.mark.parametrize("solver", [ENGINES["compiled-rk4"], ENGINES["adaptive"]],
                         ids=["compiled-rk4", "adaptive"])
def test_8_the_other_engines_refuse_hooks(solver):
    system = paper2d_system()
    with pytest.raises(SimulationError, match="takes no step hooks"):
        solver.integrate(system, 1.0, 0.1, hooks=_Recorder(system, False))


class _Counting(CooperativeSystem):
    """Counts its right-hand-side evaluations (a subclass: the numpy engines only)."""

    count = 0

    def rhs(self, t, y):
        type(self).count += 1
        return super().rhs(t, y)


@pytest.mark.parametrize("solver", [ENGINES["numpy-rk4"], ENGINES["adaptive"]],
                         ids=["numpy-rk4", "adaptive"])
def test_9_nfev_counts_the_right_hand_side_evaluations(solver):
    base = paper2d_system()
    system = _Counting(base.field, base.kinematics, base.positions, base.thetas,
                       base.formation, base.k_c)
    _Counting.count = 0
    run = solver.integrate(system, 1.0, 0.1)
    assert run.nfev == _Counting.count > 0


def test_9_the_compiled_engine_counts_four_evaluations_per_step():
    assert RK4(0.01, "compiled").integrate(paper2d_system(), 1.0, 0.1).nfev == 400


@engines
def test_10_refusals_before_running(solver):
    system = paper2d_system()
    if isinstance(solver, RK4):
        with pytest.raises(SolverOptionError, match=r"whole multiple of solver\.step") as e:
            solver.integrate(system, 1.0, 0.015)
        assert e.value.option == "output_interval"
        with pytest.raises(SolverOptionError, match=r"step = 0\.01 s is larger than the run"):
            solver.integrate(system, 0.005, 0.005)
    else:
        assert solver.check(1.0, 0.015) == 1  # dense output: any interval


def test_10_the_compiled_engine_refuses_what_it_cannot_run():
    from coopgvf import ExpressionTransform

    tf = ExpressionTransform(["x*(1 + 0.1*t)", "y"], zeta_names=["x_d", "y_d", "psi"])
    system = CooperativeSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]), [[2.0, 0.0]],
                               [0.0], transform=tf)
    with pytest.raises(SimulationError, match="engine 'compiled' needs a closed-form path"):
        RK4(0.01, "compiled").integrate(system, 1.0, 0.1)
    assert RK4(0.01).integrate(system, 1.0, 0.1).status == "success"  # auto: numpy
