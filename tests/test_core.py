"""The compiled core (_core.h) against the numpy reference, through both of its users.

At random systems and states (hypothesis): the numpy reference (``CooperativeSystem.rhs``,
``VehicleSystem.commands``), the compiled RK4 kernel (``engine="compiled"``) and the on-board
controller (``Controller.evaluate``) agree to one tolerance, :data:`TOL`. The layouts of the
rows passed to C are checked against the header itself.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from coopgvf import (
    Aircraft,
    CooperativeSystem,
    Formation,
    GuidingField,
    Prescribed,
    Static,
    Unicycle,
    simulate,
)
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.model import compiled as core
from coopgvf.model.controller import Controller
from coopgvf.model.paths import TrigPath
from coopgvf.model.vehicles import (
    SPEED_EPS,
    FixedWingModel,
    IntegratorModel,
    UnicycleModel,
)

#: The one tolerance between the numpy reference, the compiled RK4 and the controller:
#: ``|a - b| <= TOL (1 + |b|)``. The field and the RK4 agree to about 1e-14; the vehicle laws
#: read the field's rate in time, a central difference with h = 1e-5 whose round-off is about
#: 1e-16 / 1e-5 of the field, and the heading law divides it by the horizontal field's squared
#: norm (>= 0.09 in these tests): measured over 166 resolved random vehicle runs, 1.4e-10 at
#: worst (a unicycle's demanded turn rate), 1e-13 for the states.
TOL = 1e-9


def assert_close(actual, desired) -> None:
    np.testing.assert_allclose(actual, desired, rtol=TOL, atol=TOL, equal_nan=True)

HEADER = Path(core.__file__).with_name("_core.h")


def test_the_python_layouts_mirror_the_header():
    text = HEADER.read_text()
    enums = dict(re.findall(r"enum (cg_\w+) \{([^}]*)\}", text))
    assert set(enums) == set(core.MIRRORS)
    for name, (mirror, prefix) in core.MIRRORS.items():
        values = {k: int(v) for k, v in re.findall(r"(CG_\w+) = (\d+)", enums[name])}
        assert values == {prefix + k: v for k, v in mirror.members().items()}, name
    assert float(re.search(r"#define CG_SPEED_EPS (\S+)", text).group(1)) == SPEED_EPS
    assert int(re.search(r"#define CG_IN_SLOT (\d+)", text).group(1)) == core.IN_SLOT
    models = {m.code for m in (IntegratorModel, UnicycleModel, FixedWingModel)}
    assert models == {core.Model.INTEGRATOR, core.Model.UNICYCLE, core.Model.FIXED_WING}
    assert UnicycleModel.code == core.Model.UNICYCLE
    assert FixedWingModel.code == core.Model.FIXED_WING


# ----------------------------------------------------------------------------- strategies


@st.composite
def random_paths(draw, dim):
    """A closed-form path with shared, repeated and zero frequencies and a slope."""
    k = draw(st.integers(1, 3))
    num = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
    freq = st.sampled_from([0.0, 0.5, 1.0, 1.0, 2.0, 3.0])

    def mat(elements):
        return [[draw(elements) for _ in range(k)] for _ in range(dim)]

    slope = [draw(st.sampled_from([0.0, 0.0, 0.3])) for _ in range(dim)]
    amp, frq = mat(num), mat(freq)
    assume(any(slope) or np.any(np.array(amp) * np.array(frq) != 0))  # a point is no path
    return TrigPath([draw(num) for _ in range(dim)], slope, amp, frq, mat(st.floats(-3.2, 3.2)))


def random_target(kind: str, dim: int, rng):
    """A target of each kind the compiled command handles (static, the unicycle or aircraft
    from their inputs, any other from its rates)."""
    if kind == "static":
        return Static(rng.uniform(-1, 1, dim), rng.uniform(-0.5, 0.5, 1 if dim == 2 else 3))
    if kind == "prescribed":
        names = ["x", "y", "psi"] if dim == 2 else ["x", "y", "z", "r", "p", "yaw"]
        return Prescribed([f"{rng.uniform(-1, 1):.3f}*sin({rng.uniform(0.2, 1):.3f}*t)"
                           for _ in names])
    if dim == 2:
        return Unicycle(rng.uniform(-1, 1, 2), float(rng.uniform(-3, 3)),
                        f"{rng.uniform(0, 2):.3f} + 0.2*sin(t)", f"{rng.uniform(-1, 1):.3f}")
    return Aircraft(rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3),
                    [f"{rng.uniform(0, 2):.3f}", "0.1*cos(t)", "0"],
                    [f"{rng.uniform(-0.2, 0.2):.3f}", "0.05*sin(t)", "0.05*sin(t)"])


@st.composite
def random_systems(draw, dim=None, vehicles=None):
    """A random closed-form path, gains, direction, target, agents and graph in 2-D or 3-D;
    ``vehicles(rng, n)`` gives the agents' models (a VehicleSystem) when not None."""
    dim = draw(st.sampled_from([2, 3])) if dim is None else dim
    path = draw(random_paths(dim))
    gains = st.floats(0.1, 3.0)
    field = GuidingField(path, k=[draw(gains) for _ in range(dim)], g=draw(gains),
                         g_x=[draw(gains) for _ in range(dim)],
                         direction=draw(st.sampled_from([1, -1])))
    n = draw(st.integers(1, 5))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    kind = draw(st.sampled_from(["moving", "moving", "static", "prescribed"]))
    target = random_target(kind, dim, rng)
    graph = draw(st.sampled_from(["none", "chain", "ring"]))
    formation = None
    if graph == "chain" or (graph == "ring" and n < 3):
        formation = Formation.chain(n, float(rng.uniform(-1, 1))) if n > 1 else None
    elif graph == "ring":
        formation = Formation.ring(n)
    kw = {"formation": formation, "k_c": float(rng.uniform(0, 3))}
    positions, thetas = rng.uniform(-3, 3, (n, dim)), rng.uniform(-3, 3, n)
    if vehicles is None:
        return CooperativeSystem(field, target, positions, thetas, **kw)
    return VehicleSystem(field, target, positions=positions, thetas=thetas,
                         vehicles=vehicles(rng, n), headings=rng.uniform(-np.pi, np.pi, n),
                         **kw)


def random_state(system, seed: int) -> tuple[float, np.ndarray]:
    """A time and a state around the system's initial one (every component moved)."""
    rng = np.random.default_rng(seed)
    y = system.initial_state()
    return float(rng.uniform(0, 10)), y + rng.normal(0.0, 0.5, y.shape)


def controllers(system):
    return [Controller.from_system(system, i + 1, rate=50.0) for i in range(system.n_agents)]


def own_state(system, y, i):
    _, x, _ = system.split(y)
    if isinstance(system, VehicleSystem) and system.params.steered[i]:
        return np.concatenate([x[i], [system.headings_of(y)[i]]])
    return x[i]


# ----------------------------------------------------------------------------- the field


@pytest.mark.slow
@settings(max_examples=60, deadline=None, database=None)
@given(random_systems(), st.integers(0, 2**31))
def test_numpy_compiled_rk4_and_controller_agree(system, seed):
    """At a random state: the controller's command of each (integrator) agent is the numpy
    right-hand side; an RK4 run of the compiled kernel is the numpy engine's."""
    t, y = random_state(system, seed)
    try:
        rhs = system.rhs(t, y)
    except Exception:  # an aircraft target moved to its pitch singularity
        assume(False)
    _, xdot, thetadot = system.split(rhs)
    zeta, _, theta = system.split(y)
    for i, ctrl in enumerate(controllers(system)):
        assert ctrl.compiled
        cmd = ctrl.evaluate(t, own_state(system, y, i), theta[i], zeta,
                            {j: theta[j - 1] for j in ctrl.neighbours})
        assert_close(cmd.velocity, xdot[i])
        assert_close(cmd.thetadot, thetadot[i])
    kw = {"method": "rk4", "step": 0.01, "output_interval": 0.1}
    fast = simulate(system, 0.5, engine="compiled", **kw)
    slow = simulate(system, 0.5, engine="numpy", **kw)
    assert fast.status == slow.status
    assert_close(fast.t, slow.t)
    for name in ("position", "theta", "target_state", "path_error", "coordination_error",
                 "field_norm"):
        assert_close(getattr(fast, name), getattr(slow, name))


# ----------------------------------------------------------------------------- the vehicles


def unicycles(rng, n):
    return [UnicycleModel(v_min=float(rng.uniform(0, 0.5)), v_max=float(rng.uniform(1, 4)),
                          turn_rate_max=float(rng.uniform(0.5, 8)),
                          k_psi=float(rng.uniform(0.5, 5)),
                          speed=None if rng.uniform() < 0.7 else float(rng.uniform(0.6, 1)))
            for _ in range(n)]


def fixed_wings(rng, n):
    models = []
    for _ in range(n):
        lo = float(rng.uniform(0.3, 1.0))
        models.append(FixedWingModel(
            v_min=lo, v_max=lo + float(rng.uniform(0.5, 3)),
            climb_rate_max=float(rng.uniform(0.1, 1)), bank_max=float(rng.uniform(0.2, 0.8)),
            turn_rate_max=None if rng.uniform() < 0.5 else float(rng.uniform(0.5, 3)),
            speed=None if rng.uniform() < 0.7 else lo + 0.2))
    models[0] = IntegratorModel(v_max=float(rng.uniform(0.5, 3))) if n > 2 else models[0]
    return models


@pytest.mark.parametrize("dim, models", [(2, unicycles), (3, fixed_wings)],
                         ids=["unicycle", "fixed-wing"])
@settings(max_examples=40, deadline=None, database=None)
@given(data=st.data())
def test_controller_commands_are_the_vehicle_laws(dim, models, data):
    """The controller's commands equal VehicleSystem's laws (coopgvf.model.vehicles) at random
    states."""
    system = data.draw(random_systems(dim=dim, vehicles=models))
    t, y = random_state(system, data.draw(st.integers(0, 2**31)))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sim = system.commands(t, y)
    except Exception:  # an aircraft target moved to its pitch singularity
        assume(False)
    # the heading rate divides by the horizontal field's squared norm: away from zero
    assume(np.all(np.hypot(sim["u"][:, 0], sim["u"][:, 1]) > 0.1))
    zeta, _, theta = system.split(y)
    for i, ctrl in enumerate(controllers(system)):
        assert ctrl.compiled
        cmd = ctrl.evaluate(t, own_state(system, y, i), theta[i], zeta,
                            {j: theta[j - 1] for j in ctrl.neighbours})
        assert_close(cmd.velocity, sim["xdot"][i])
        assert_close(
            [cmd.speed, cmd.turn_rate, cmd.roll, cmd.climb_rate, cmd.heading, cmd.thetadot],
            [sim["speed"][i], sim["omega"][i], sim["roll"][i], sim["climb"][i],
             sim["psi_d"][i], sim["thetadot"][i]])


def integrators(rng, n):
    return [IntegratorModel(v_max=None if rng.uniform() < 0.3 else float(rng.uniform(0.5, 3)))
            for _ in range(n)]


VEHICLE_SERIES = ("heading", "speed", "speed_command", "turn_rate_command", "roll_command",
                  "climb_rate_command", "field_speed", "demand_speed", "demand_turn_rate",
                  "demand_climb_rate", "demand_bank")


@pytest.mark.parametrize("dim, models, wind", [
    (2, integrators, False),
    pytest.param(3, integrators, False, marks=pytest.mark.slow),  # 2 s each: make test only
    pytest.param(2, unicycles, False, marks=pytest.mark.slow),  # 5 s: make test only
    pytest.param(3, fixed_wings, False, marks=pytest.mark.slow),
    pytest.param(3, fixed_wings, True, marks=pytest.mark.slow)],
    ids=["integrator-2d", "integrator-3d", "unicycle", "fixed-wing", "fixed-wing-wind"])
# about half the random systems are unresolved by the 0.01 s step or start with a nearly
# vertical field (both filtered out below): expected, not a strategy gone wrong
@settings(max_examples=15, deadline=None, database=None,
          suppress_health_check=[HealthCheck.filter_too_much])
@given(data=st.data())
def test_compiled_rk4_of_vehicles_is_the_numpy_engine(dim, models, wind, data):
    """From a random state (positions, thetas, headings, and a wind), a compiled RK4 run of a
    vehicle system (the laws of _core.h) is the numpy engine's (coopgvf.model.vehicles) to TOL:
    states,
    every vehicle series of result.extra and the feasibility report."""
    system = data.draw(random_systems(dim=dim, vehicles=models))
    if wind:
        rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
        system = VehicleSystem(system.field, system.kinematics, positions=system.positions,
                               thetas=system.thetas, formation=system.formation,
                               k_c=system.k_c, vehicles=system.vehicles,
                               headings=system.headings, wind=rng.uniform(-0.5, 0.5, 3))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            u = system.commands(0.0, system.initial_state())["u"]
    except Exception:  # an aircraft target at its pitch singularity
        assume(False)
    # the heading rate divides by the horizontal field's squared norm: away from zero
    assume(np.all(np.hypot(u[:, 0], u[:, 1]) > 0.3))
    kw = {"method": "rk4", "step": 0.01, "output_interval": 0.05}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a random start may be infeasible
        fast = simulate(system, 0.3, engine="compiled", **kw)
        slow = simulate(system, 0.3, engine="numpy", **kw)
        half = simulate(system, 0.3, engine="numpy", **{**kw, "step": 0.005})
    # Random gains can make the heading law stiff (its rate divides by the horizontal field's
    # squared norm): where the 0.01 s RK4 step does not resolve the run, it amplifies round-off
    # tenfold per step and no two evaluation orders agree (theta 5.8 apart after 0.3 s in one
    # draw, from 1e-16 at 0.04 s). The engines are compared where the step resolves the run:
    # halving it changes the states by less than 1e-6.
    assume(slow.success and half.success)
    assume(np.allclose(half.theta, slow.theta, rtol=0, atol=1e-6)
           and np.allclose(half.position, slow.position, rtol=0, atol=1e-6))
    assert fast.status == slow.status
    assert_close(fast.t, slow.t)
    for name in ("position", "theta", "target_state", "path_error", "coordination_error"):
        assert_close(getattr(fast, name), getattr(slow, name))
    for name in VEHICLE_SERIES:
        assert_close(fast.extra[name][1], slow.extra[name][1])
    assert fast.attrs["feasible"] == slow.attrs["feasible"]
    assert_same_report(fast.attrs["infeasibilities"], slow.attrs["infeasibilities"])
    assert_same_report([fast.attrs["infeasible_first"] or {}],
                       [slow.attrs["infeasible_first"] or {}])


def assert_same_report(fast: list[dict], slow: list[dict]) -> None:
    """The same violations (agent, reason, unit, sample times), their numbers to TOL."""
    assert len(fast) == len(slow)
    for a, b in zip(fast, slow, strict=True):
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], float):
                assert_close(a[k], b[k])
            else:
                assert a[k] == b[k], k


# ----------------------------------------------------------------------------- no compiler


def test_without_the_compiled_core_the_controller_uses_numpy(monkeypatch):
    """An install without a C compiler: the same commands, from the numpy code."""
    from coopgvf.scenario import load_scenario

    system = load_scenario("paper-3d-fixed-wing").build_system()
    t, y = random_state(system, 3)
    zeta, _, theta = system.split(y)
    fast = [c.evaluate(t, own_state(system, y, i), theta[i], zeta, list(theta[np.array(
        c.neighbours, dtype=int) - 1])) for i, c in enumerate(controllers(system))]
    monkeypatch.setattr(core, "_LIBRARY", [None])
    assert not core.available()
    for i, ctrl in enumerate(controllers(system)):
        assert not ctrl.compiled
        slow = ctrl.evaluate(t, own_state(system, y, i), theta[i], zeta,
                             list(theta[np.array(ctrl.neighbours, dtype=int) - 1]))
        assert_close(slow.velocity, fast[i].velocity)
        assert_close(slow[1:], fast[i][1:])


def test_numba_is_neither_a_dependency_nor_imported():
    from importlib.metadata import requires

    assert not [r for r in requires("coopgvf") if re.match(r"(numba|llvmlite)\b", r)]
    code = ("import sys; from coopgvf.scenario import load_scenario; "
            "load_scenario('paper-2d-unicycle').controller(1); "
            "print(sorted(m for m in ('numba', 'llvmlite') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"


def test_aircraft_target_singularity_is_named_by_the_controller():
    from coopgvf.errors import AttitudeSingularityError

    system = CooperativeSystem(GuidingField(TrigPath([0, 0, 0], [0, 0, 0.1], [[1], [1], [0]],
                                                     [[1], [1], [1]], [[0], [-math.pi / 2],
                                                                       [0]])),
                               Aircraft([0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0.1, 0]),
                               [[1.0, 0.0, 0.0]], [0.0])
    ctrl = Controller.from_system(system, 1)
    assert ctrl.compiled
    with pytest.raises(AttitudeSingularityError):
        ctrl.evaluate(0.0, [1.0, 0.0, 0.0], 0.0, [0, 0, 0, 0, math.pi / 2, 0])


@pytest.mark.parametrize("name", ["paper-2d-unicycle", "paper-3d-fixed-wing"])
def test_measured_target_rates_in_the_compiled_command(name, monkeypatch):
    """``(zeta, zetadot)`` and ``(zeta, zetadot, zetaddot)`` for the targets whose rates the
    compiled command computes itself: the model's zetadot gives the model's command, and a
    measured zetaddot gives the numpy code's command."""
    from coopgvf.model.controller import target_rate
    from coopgvf.scenario import load_scenario

    system = load_scenario(name).build_system()
    t, y = random_state(system, 11)
    zeta, _, theta = system.split(y)
    rate = target_rate(system.kinematics)
    zetadot = rate(t, zeta)
    zdd = (rate(t + 1e-3, zeta + 1e-3 * zetadot) - rate(t - 1e-3, zeta - 1e-3 * zetadot)) / 2e-3
    ctrl = Controller.from_system(system, 1)
    own = own_state(system, y, 0)
    nbr = {j: theta[j - 1] for j in ctrl.neighbours}
    model = ctrl.evaluate(t, own, theta[0], zeta, nbr)
    measured = ctrl.evaluate(t, own, theta[0], (zeta, zetadot), nbr)
    assert_close(measured.velocity, model.velocity)
    assert_close(measured[1:], model[1:])
    fast = ctrl.evaluate(t, own, theta[0], (zeta, zetadot, zdd), nbr)
    monkeypatch.setattr(core, "_LIBRARY", [None])
    slow = Controller.from_system(system, 1).evaluate(t, own, theta[0], (zeta, zetadot, zdd),
                                                      nbr)
    assert_close(fast.velocity, slow.velocity)
    assert_close(fast[1:], slow[1:])
