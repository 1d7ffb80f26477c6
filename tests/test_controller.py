"""The controller API: the same command as the simulator, fast, usable in a fixed-rate loop."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import paper3d_system
from coopgvf import (
    Aircraft,
    Circle,
    Ellipse,
    ExpressionTransform,
    GuidingField,
    Prescribed,
    SplinePath,
    Static,
    Unicycle,
    simulate,
)
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.errors import CoopGVFError
from coopgvf.model.controller import Command, Controller, target_rate
from coopgvf.model.vehicles import FixedWingModel, IntegratorModel, UnicycleModel
from coopgvf.scenario import load_scenario


def mid_run_state(system, t_end=2.0):
    """A state reached by the simulator (not a hand-made one), and its time."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # feasibility does not matter here
        res = simulate(system, t_end, rtol=1e-8, atol=1e-10, output_interval=t_end / 4)
    k = len(res.t) - 1
    y = np.concatenate([res.target_state[k], res.position[k].ravel(), res.theta[k]])
    if isinstance(system, VehicleSystem):
        heading = res.extra["heading"][1][k]
        y = np.concatenate([y, heading[system.params.steered]])
    return float(res.t[k]), y


def own_state(system, y, i):
    _, x, _ = system.split(y)
    if isinstance(system, VehicleSystem) and system.params.steered[i]:
        return np.concatenate([x[i], [system.headings_of(y)[i]]])
    return x[i]


def assert_close(a: Command, b: Command, atol: float = 0.0) -> None:
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=atol)
    np.testing.assert_allclose(a[1:], b[1:], rtol=0, atol=atol, equal_nan=True)


def assert_same_commands(system, t, y, atol=1e-9):
    sim = system.commands(t, y)
    zeta, _, theta = system.split(y)
    for i in range(system.n_agents):
        ctrl = Controller.from_system(system, i + 1, rate=50.0)
        nbr = {j: theta[j - 1] for j in ctrl.neighbours}
        cmd = ctrl.evaluate(t, own_state(system, y, i), theta[i], zeta, nbr)
        np.testing.assert_allclose(cmd.velocity, sim["xdot"][i], rtol=0, atol=atol)
        np.testing.assert_allclose(
            [cmd.speed, cmd.turn_rate, cmd.roll, cmd.climb_rate, cmd.heading, cmd.thetadot],
            [sim["speed"][i], sim["omega"][i], sim["roll"][i], sim["climb"][i], sim["psi_d"][i],
             sim["thetadot"][i]], rtol=0, atol=atol, equal_nan=True)
        assert cmd.theta == pytest.approx(theta[i] + sim["thetadot"][i] / 50.0, abs=atol)
        # the sequence form of the neighbours' thetas gives the same command
        seq = ctrl.evaluate(t, own_state(system, y, i), theta[i], zeta,
                            [theta[j - 1] for j in ctrl.neighbours])
        assert_close(seq, cmd)


@pytest.mark.parametrize("name", ["paper-2d-unicycle", "paper-3d-fixed-wing"])
def test_command_equals_the_simulator_on_the_builtins(name):
    system = load_scenario(name).build_system()
    t, y = mid_run_state(system, 2.0 if name.startswith("paper-2d") else 20.0)
    assert Controller.from_system(system, 1).compiled
    assert_same_commands(system, t, y)


def test_command_equals_the_simulator_for_mixed_models_and_constant_speed():
    base = paper3d_system()
    models = [IntegratorModel(), IntegratorModel(v_max=0.8),
              FixedWingModel(v_min=0.5, v_max=3.0, climb_rate_max=0.3, bank_max=0.4),
              FixedWingModel(v_min=0.5, v_max=3.0, speed=1.5, turn_rate_max=1.0)]
    system = VehicleSystem(base.field, base.kinematics, positions=base.positions,
                           thetas=base.thetas, formation=base.formation, k_c=base.k_c,
                           vehicles=models, headings=[0.0, 0.0, 1.0, -2.0])
    t, y = mid_run_state(system)
    assert_same_commands(system, t, y)


@pytest.mark.slow
def test_command_equals_the_simulator_on_the_generic_path():
    """A spline path on a deforming frame goes through the numpy code of the simulator."""
    scale = "(1 + 0.2*sin(0.5*t))"
    frame = ExpressionTransform(
        [f"((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / {scale}",
         f"(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / {scale}"],
        zeta_names=["x_d", "y_d", "psi"])
    path = SplinePath([[2, 0], [0, 1], [-2, 0], [0, -1]], closed=True)
    from coopgvf import Formation

    system = VehicleSystem(
        GuidingField(path), Unicycle([0, 0], 0.3, 0.5, "0.2*sin(t)"),
        positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 0.0],
        formation=Formation(2, [(1, 2)], [1.0]), k_c=1.0, transform=frame,
        vehicles=[UnicycleModel(v_max=3.0, turn_rate_max=4.0), IntegratorModel(v_max=2.0)])
    t, y = mid_run_state(system)
    assert not Controller.from_system(system, 1).compiled
    assert_same_commands(system, t, y, atol=1e-8)


def test_static_target_and_a_given_second_derivative():
    system = VehicleSystem(GuidingField(Circle(1.0)), Static([0.5, 0.0]), positions=[[3.0, 0.0]],
                           thetas=[0.2], vehicles=UnicycleModel(v_max=2.0), headings=[1.0])
    t, y = mid_run_state(system)
    assert_same_commands(system, t, y)
    # a measured second derivative replaces the target's model, to O(h^2)
    target = Prescribed(["cos(t)", "sin(2*t)", "0.5*t"])
    system = VehicleSystem(GuidingField(Ellipse(2.0, 1.0)), target, positions=[[3.0, 0.0]],
                           thetas=[0.2], vehicles=UnicycleModel(v_max=4.0), headings=[1.0])
    ctrl = Controller.from_system(system, 1)
    zeta, zd = target.state(1.3), target.derivative(1.3, None)
    h = 1e-4
    zdd = (target.derivative(1.3 + h, None) - target.derivative(1.3 - h, None)) / (2 * h)
    a = ctrl.evaluate(1.3, [3.0, 0.5, 1.0], 0.2, zeta)
    b = ctrl.evaluate(1.3, [3.0, 0.5, 1.0], 0.2, (zeta, zd, zdd))
    c = ctrl.evaluate(1.3, [3.0, 0.5, 1.0], 0.2, (zeta, zd))
    assert a.turn_rate == pytest.approx(b.turn_rate, abs=1e-6)
    assert_close(a, c)


def test_target_rate_equals_the_kinematics():
    rate = "0.01*pi/180*sin(t)"
    targets = [
        Static([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]),
        Unicycle([0, 0], 0.3, "1 + 0.1*t", "0.5*sin(t)"),
        Aircraft([0, 0, 1], [0.1, 0.2, 0.3], ["1 + 0.1*sin(t)", "0.1*cos(t)", 0.2],
                 [rate, "0.1", rate]),
        Prescribed(["t", "2*t**2", "sin(t)"]),
    ]
    for tgt in targets:
        zeta = tgt.initial_state() + 0.05
        np.testing.assert_allclose(target_rate(tgt)(0.7, zeta), tgt.derivative(0.7, zeta),
                                   rtol=0, atol=1e-14)
    from coopgvf.errors import AttitudeSingularityError

    with pytest.raises(AttitudeSingularityError):
        target_rate(targets[2])(0.0, [0, 0, 0, 0, np.pi / 2, 0])


def test_theta_advances_by_one_fixed_step_and_resets():
    ctrl = load_scenario("paper-2d-unicycle").controller(2, rate=50.0)
    assert ctrl.neighbours == (1,) and ctrl.theta == 0.0
    zeta = np.array([0.0, 0.0, np.pi / 4])
    first = ctrl.command(0.0, [1.0, -2.0, 0.3], zeta, {1: 0.0})
    assert isinstance(first, Command)
    assert first.theta == pytest.approx(first.thetadot / 50.0) and ctrl.theta == first.theta
    second = ctrl.command(0.02, [1.0, -2.0, 0.3], zeta, {1: 0.0})
    assert second.theta == pytest.approx(first.theta + second.thetadot / 50.0)
    ctrl.reset()
    assert ctrl.theta == 0.0
    # a neighbour not heard is left out of the consensus
    alone = ctrl.evaluate(0.0, [1.0, -2.0, 0.3], 0.0, zeta, {})
    none = ctrl.evaluate(0.0, [1.0, -2.0, 0.3], 0.0, zeta, None)
    assert_close(alone, none)
    assert alone.thetadot != pytest.approx(first.thetadot)


def test_controller_refuses_bad_inputs():
    ctrl = load_scenario("paper-2d-unicycle").controller(1)
    zeta = np.zeros(3)
    with pytest.raises(CoopGVFError, match="3 entries"):
        ctrl.command(0.0, [1.0, 2.0], zeta)
    with pytest.raises(CoopGVFError, match="target's state must have 3 entries"):
        ctrl.command(0.0, [1.0, 2.0, 0.0], np.zeros(4))
    with pytest.raises(CoopGVFError, match="1 neighbours"):
        ctrl.command(0.0, [1.0, 2.0, 0.0], zeta, [0.1, 0.2])
    with pytest.raises(CoopGVFError, match=r"agent must be 1\.\.2"):
        load_scenario("paper-2d-unicycle").controller(3)
    with pytest.raises(CoopGVFError, match="rate"):
        Controller(GuidingField(Circle(1.0)), Static([0, 0]), rate=0.0)
    with pytest.raises(CoopGVFError, match="3-D only"):
        Controller(GuidingField(Circle(1.0)), Static([0, 0]), FixedWingModel())


def test_a_50_hz_loop_reaches_the_path_and_the_formation():
    """Each robot runs its own controller at 50 Hz, holding its command for 20 ms."""
    sc = load_scenario("paper-2d-unicycle")
    system = sc.build_system()
    ctrls = [Controller.from_system(system, i + 1, rate=50.0) for i in range(2)]
    target = system.kinematics
    zeta = target.initial_state()
    state = [np.array([*system.positions[i], system.headings[i]]) for i in range(2)]
    dt = 0.02
    rate = target_rate(target)
    for k in range(int(15.0 / dt)):
        t = k * dt
        thetas = {c.agent: c.theta for c in ctrls}  # broadcast at the tick
        cmds = [c.command(t, s, zeta, thetas) for c, s in zip(ctrls, state, strict=True)]
        for s, cmd in zip(state, cmds, strict=True):  # the vehicle moves for one tick
            s[2] += 0.5 * dt * cmd.turn_rate
            s[:2] += dt * cmd.speed * np.array([np.cos(s[2]), np.sin(s[2])])
            s[2] += 0.5 * dt * cmd.turn_rate
        k1 = rate(t, zeta)  # and so does the target (RK4)
        k2 = rate(t + dt / 2, zeta + dt / 2 * k1)
        k3 = rate(t + dt / 2, zeta + dt / 2 * k2)
        k4 = rate(t + dt, zeta + dt * k3)
        zeta = zeta + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = 15.0
    for c, s in zip(ctrls, state, strict=True):
        err = np.linalg.norm(system.transform.forward(s[:2], zeta, t)
                             - system.field.path.evaluate(c.theta))
        assert err < 0.02  # 0.5 % of the ellipse's 4 m
    assert abs(ctrls[0].theta - ctrls[1].theta - np.pi / 4) < 0.01


def test_a_controller_built_from_objects_imports_no_pydantic_or_sympy():
    """On board, a controller built from objects (not a scenario file) needs neither the
    scenario layer's pydantic nor sympy (docs/performance.md quotes its start-up)."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from coopgvf.model.controller import Controller\n"
        "from coopgvf.model.field import GuidingField\n"
        "from coopgvf.model.targets import Unicycle\n"
        "from coopgvf.model.paths import Ellipse\n"
        "from coopgvf.model.vehicles import UnicycleModel\n"
        "c = Controller(GuidingField(Ellipse(2.0, 1.0), k=1.0),\n"
        "               Unicycle([0.0, 0.0], 0.0, speed=0.2, turn_rate='0.1*sin(t)'),\n"
        "               UnicycleModel(speed=1.0), neighbours=[(2, 1.0, 1.0)], k_c=1.0)\n"
        "c.command(0.0, [2.0, 1.0, 0.3], [0.0, 0.0, 0.7], {2: 0.1})\n"
        "print(c.compiled, sorted(m for m in ('pydantic', 'sympy', 'coopgvf.scenario')"
        " if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")[0]
    assert out.endswith("[]"), out
