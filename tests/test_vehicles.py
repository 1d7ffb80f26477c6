"""Vehicle models: the field's derivatives used by the heading law, convergence, limits,
feasibility, the built-in vehicle scenarios and their results."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import paper2d_system, paper3d_system
from coopgvf import (
    Aircraft,
    Circle,
    CooperativeSystem,
    Ellipse,
    ExpressionTransform,
    GuidingField,
    Lissajous,
    Prescribed,
    Static,
    Unicycle,
    simulate,
)
from coopgvf.engine.result import SimulationResult
from coopgvf.engine.vehicle_system import VehicleSystem
from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.model.field import inertial_command
from coopgvf.model.vehicles import (
    FixedWingModel,
    IntegratorModel,
    UnicycleModel,
    field_jacobians,
    field_time_derivative,
    heading_correction,
)
from coopgvf.outputs.figures.vehicles import plot_vehicle_result
from coopgvf.scenario import dump_scenario, load_scenario, load_text
from coopgvf.scenario.runner import run

UNICYCLE_1MS = ["agents.0.v_max=1", "agents.1.v_max=1"]


def path_size(path) -> float:
    """Largest distance between two points of a closed path (sampled over one period)."""
    pts = path.evaluate(np.linspace(0.0, path.period, 721))
    return float(np.max(np.linalg.norm(pts[:, None] - pts[None], axis=-1)))


def u_of(field, transform, x, theta, zeta, zetadot, t):
    return inertial_command(field, transform, x, theta, zeta, zetadot, t)[0]


def scaled_frame():
    """A unicycle target's frame that also breathes in size: a non-rigid transform."""
    scale = "(1 + 0.3*sin(0.5*t))"
    return ExpressionTransform(
        [f"((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / {scale}",
         f"(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / {scale}"],
        zeta_names=["x_d", "y_d", "psi"],
    )


# ----------------------------------------------------------------------------- derivatives

CASES = {
    "rigid-2d": lambda: (paper2d_system(), [[2.5, 0.3], [-1.0, 1.7]], [0.4, -2.0], 1.3),
    "rigid-3d": lambda: (paper3d_system(), [[1.0, 0.5, 0.2], [-1.5, 0.3, 2.0]], [0.7, 3.0],
                         2.1),
    "deforming-2d": lambda: (paper2d_system(transform=scaled_frame()), [[2.5, 0.3], [0.2, 1.0]],
                             [0.4, 1.0], 0.8),
}


@pytest.mark.parametrize("case", CASES)
def test_field_jacobians_match_finite_differences(case):
    system, x, theta, t = CASES[case]()
    x, theta = np.array(x), np.array(theta)
    zeta = system.kinematics.initial_state() + 0.1 * np.arange(system.kinematics.state_size)
    zetadot = system.kinematics.derivative(t, zeta)
    fld, tf = system.field, system.transform
    u, chi_theta, dudx, dudth = field_jacobians(fld, tf, x, theta, zeta, zetadot, t)
    u0, w0 = inertial_command(fld, tf, x, theta, zeta, zetadot, t)
    np.testing.assert_allclose(u, u0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(chi_theta, w0, rtol=0, atol=1e-14)
    h = 1e-5
    for k in range(system.dim):
        e = np.zeros(system.dim)
        e[k] = h
        fd = (u_of(fld, tf, x + e, theta, zeta, zetadot, t)
              - u_of(fld, tf, x - e, theta, zeta, zetadot, t)) / (2 * h)
        np.testing.assert_allclose(dudx[..., k], fd, rtol=0, atol=1e-8, err_msg=f"column {k}")
    fd = (u_of(fld, tf, x, theta + h, zeta, zetadot, t)
          - u_of(fld, tf, x, theta - h, zeta, zetadot, t)) / (2 * h)
    np.testing.assert_allclose(dudth, fd, rtol=0, atol=1e-8)


def test_guiding_field_jacobian_matches_finite_differences():
    fld = GuidingField(Lissajous.paper_3d(), k=[1.0, 2.0, 0.5], g=0.7, g_x=[1.0, 0.5, 2.0])
    xp, theta = np.array([0.3, -0.4, 1.2]), 0.9
    jac = fld.jacobian(xp, theta)
    h = 1e-6
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        plus = fld.extended(xp + e[:3], theta + e[3])
        minus = fld.extended(xp - e[:3], theta - e[3])
        np.testing.assert_allclose(jac[:, k], (plus - minus) / (2 * h), atol=1e-8)


def prescribed_cases():
    return {
        "turning-2d": (GuidingField(Ellipse(2.0, 1.0)),
                       Prescribed(["2*cos(0.7*t)", "sin(1.3*t)", "0.5*t + 0.3*sin(2*t)"]),
                       None, [[2.5, 0.3], [-1.0, 1.7]]),
        "tumbling-3d": (GuidingField(Lissajous.paper_3d()),
                        Prescribed(["t", "0.5*sin(t)", "1 + 0.2*cos(2*t)", "0.3*sin(t)",
                                    "0.2*cos(0.5*t)", "0.4*t"]),
                        None, [[1.0, 0.5, 0.2], [-1.5, 0.3, 2.0]]),
        "deforming-2d": (GuidingField(Ellipse(2.0, 1.0)),
                         Prescribed(["cos(t)", "sin(t)", "t"]), scaled_frame(),
                         [[2.5, 0.3], [0.2, 1.0]]),
    }


@pytest.mark.parametrize("case", ["turning-2d", "tumbling-3d", "deforming-2d"])
@pytest.mark.slow
def test_field_time_derivative_matches_the_exact_motion(case):
    fld, target, tf, x = prescribed_cases()[case]
    tf = tf or target.transform()
    x, theta, t = np.array(x), np.array([0.4, -2.0]), 1.1

    def u_at(s):  # the frame's exact state at time s, the agents held fixed
        return u_of(fld, tf, x, theta, target.state(s), target.derivative(s, None), s)

    h = 1e-4
    exact = (u_at(t + h) - u_at(t - h)) / (2 * h)
    zeta, zetadot = target.state(t), target.derivative(t, None)
    dudt = field_time_derivative(fld, tf, target.derivative, x, theta, zeta, zetadot, t)
    np.testing.assert_allclose(dudt, exact, rtol=0, atol=1e-7)
    # with the target's second derivative given instead of its model
    zdd = (target.derivative(t + h, None) - target.derivative(t - h, None)) / (2 * h)
    given_ = field_time_derivative(fld, tf, None, x, theta, zeta, zetadot, t, zetaddot=zdd)
    np.testing.assert_allclose(given_, exact, rtol=0, atol=1e-6)


def test_field_time_derivative_of_an_integrated_target():
    """``zeta(t +- h)`` predicted from the kinematics (the aircraft's ODE, not a formula)."""
    system = paper3d_system()
    kin, fld, tf = system.kinematics, system.field, system.transform
    res = simulate(CooperativeSystem(fld, kin, positions=[[0.0, 0.0, 0.0]], thetas=[0.0]),
                   2.0, rtol=1e-13, atol=1e-13, output_interval=1e-3)
    k = 1000
    x, theta = np.array([[1.0, 0.5, 0.2]]), np.array([0.7])

    def u_at(j):
        z = res.target_state[j]
        return u_of(fld, tf, x, theta, z, kin.derivative(res.t[j], z), res.t[j])

    exact = (u_at(k + 1) - u_at(k - 1)) / (res.t[k + 1] - res.t[k - 1])
    z = res.target_state[k]
    dudt = field_time_derivative(fld, tf, kin.derivative, x, theta, z, kin.derivative(res.t[k], z),
                                 res.t[k])
    np.testing.assert_allclose(dudt, exact, rtol=0, atol=1e-6)


@pytest.mark.slow
def test_heading_rate_law_follows_the_field_along_the_motion():
    """``udot = du/dX Xdot + du/dtheta thetadot + du/dt`` equals the derivative of ``u``
    along a simulated unicycle trajectory, and so does ``psidot_d``."""
    sc = load_scenario("paper-2d-unicycle", ["t_end=3"])
    system = sc.build_system()
    res = simulate(system, 3.0, output_interval=1e-3, rtol=1e-12, atol=1e-12)
    heading = res.extra["heading"][1]
    kin, fld, tf = system.kinematics, system.field, system.transform

    def state(j):
        return np.concatenate([res.target_state[j], res.position[j].ravel(), res.theta[j],
                               heading[j]])

    def u_at(j):
        z = res.target_state[j]
        return u_of(fld, tf, res.position[j], res.theta[j], z, kin.derivative(res.t[j], z),
                    res.t[j])

    for k in (500, 1500, 2500):
        c = system.commands(res.t[k], state(k))
        dt = res.t[k + 1] - res.t[k - 1]
        np.testing.assert_allclose(c["udot"], (u_at(k + 1) - u_at(k - 1)) / dt, atol=2e-5)
        psi_d = [np.unwrap(np.arctan2(u_at(j)[:, 1], u_at(j)[:, 0])) for j in (k - 1, k + 1)]
        np.testing.assert_allclose(c["psid_dot"], (psi_d[1] - psi_d[0]) / dt, atol=2e-5)


def test_heading_correction_is_the_sine_law_then_full_strength():
    e = np.linspace(-np.pi, np.pi, 101)
    h = heading_correction(e)
    near = np.abs(e) <= np.pi / 2
    np.testing.assert_allclose(h[near], np.sin(e[near]), atol=1e-15)
    assert np.all(np.abs(h[~near]) == 1.0)
    assert heading_correction(np.pi) == 1.0  # no rest at the antipodal point
    assert np.all(h * e >= 0)


# ----------------------------------------------------------------------------- convergence


@settings(max_examples=10, deadline=None, database=None)
@given(
    radius=st.floats(0.5, 3.0),
    x=st.floats(-8.0, 8.0),
    y=st.floats(-8.0, 8.0),
    heading=st.floats(-math.pi, math.pi),
    theta=st.floats(-math.pi, math.pi),
)
@pytest.mark.slow
def test_unicycle_with_enough_speed_converges_on_a_static_circle_from_any_start(
    radius, x, y, heading, theta
):
    system = VehicleSystem(
        GuidingField(Circle(radius)), Static([0.0, 0.0]), positions=[[x, y]], thetas=[theta],
        vehicles=UnicycleModel(v_max=2 * radius + 2.0, turn_rate_max=4.0, k_psi=3.0),
        headings=[heading],
    )
    res = simulate(system, 30.0, method="rk4", step=0.02, output_interval=0.5)
    assert res.success, res.message
    assert res.path_error[-1, 0] < 1e-4 * radius, res.path_error[::6, 0]
    assert res.attrs["feasible"]


@pytest.mark.slow
def test_a_unicycle_facing_away_from_the_field_turns_round():
    def system(heading=None):
        return VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
                             positions=[[3.0, 0.0]], thetas=[0.0],
                             vehicles=UnicycleModel(v_max=4.0, turn_rate_max=4.0, k_psi=3.0),
                             headings=None if heading is None else [heading])

    away = system(None).headings[0] + np.pi  # exactly antipodal: sin(psi_d - psi) = 0
    sys_ = system(away)
    c = sys_.commands(0.0, sys_.initial_state())
    assert abs(c["omega"][0] - c["psid_dot"][0]) == pytest.approx(3.0)  # full strength
    res = simulate(sys_, 20.0, rtol=1e-9, atol=1e-11)
    assert res.path_error[-1, 0] < 1e-6


@pytest.mark.slow
def test_plain_integrator_vehicles_reproduce_the_paper():
    base = paper2d_system()
    veh = VehicleSystem(base.field, base.kinematics, positions=base.positions,
                        thetas=base.thetas, formation=base.formation, k_c=base.k_c,
                        vehicles=IntegratorModel())
    assert veh.state_size == base.state_size
    np.testing.assert_array_equal(veh.rhs(0.3, base.initial_state()),
                                  base.rhs(0.3, base.initial_state()))
    a, b = simulate(base, 3.0), simulate(veh, 3.0)
    np.testing.assert_allclose(b.position, a.position, atol=1e-12)
    assert b.attrs["feasible"] and "feasible" not in a.attrs
    # a speed limit caps the speed and keeps the direction
    lim = VehicleSystem(base.field, base.kinematics, positions=base.positions,
                        thetas=base.thetas, formation=base.formation, k_c=base.k_c,
                        vehicles=IntegratorModel(v_max=1.5))
    c = lim.commands(0.0, lim.initial_state())
    d = base.rhs(0.0, base.initial_state())[3:7].reshape(2, 2)
    assert np.all(np.linalg.norm(c["xdot"], axis=1) <= 1.5 + 1e-12)
    np.testing.assert_allclose(c["xdot"] / np.linalg.norm(c["xdot"], axis=1)[:, None],
                               d / np.linalg.norm(d, axis=1)[:, None], atol=1e-12)


@pytest.mark.slow
def test_constant_speed_scales_thetadot():
    system = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]), positions=[[3.0, 0]],
                           thetas=[0.0], vehicles=UnicycleModel(speed=1.5), headings=[0.0])
    c = system.commands(0.0, system.initial_state())
    u, w = inertial_command(system.field, system.transform, [[3.0, 0.0]], [0.0],
                            [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert c["speed"][0] == 1.5
    np.testing.assert_allclose(c["thetadot"], 1.5 * w / np.linalg.norm(u, axis=1))
    res = simulate(system, 30.0, rtol=1e-8, atol=1e-10)
    assert res.path_error[-1, 0] < 1e-5
    np.testing.assert_allclose(res.extra["speed"][1][:, 0], 1.5, atol=1e-12)


def test_fixed_wing_laws_at_one_state():
    model = FixedWingModel(v_min=12.0, v_max=25.0, climb_rate_max=2.0, bank_max=0.3, k_psi=2.0)
    system = VehicleSystem(
        GuidingField(Lissajous.paper_3d(), k=0.05),
        Static([0.0, 0.0, 100.0]), positions=[[300.0, 0.0, 0.0]], thetas=[0.0],
        vehicles=model, headings=[0.0],
    )
    c = system.commands(0.0, system.initial_state())
    v, omega, roll, climb = c["speed"][0], c["omega"][0], c["roll"][0], c["climb"][0]
    assert 12.0 <= v <= 25.0
    assert climb == pytest.approx(2.0)  # far below the path: climbing at the limit
    assert abs(omega) == pytest.approx(9.80665 * math.tan(0.3) / v)  # bank-limited turn
    assert roll == pytest.approx(math.copysign(0.3, omega))
    xdot = c["xdot"][0]
    assert np.linalg.norm(xdot) == pytest.approx(v)
    assert xdot[2] == pytest.approx(2.0)


# ----------------------------------------------------------------------------- the built-ins


@pytest.fixture(scope="module")
def unicycle_run():
    return run(load_scenario("paper-2d-unicycle"))


@pytest.fixture(scope="module")
def fixed_wing_run():
    return run(load_scenario("paper-3d-fixed-wing"))


@pytest.mark.parametrize("which", ["unicycle_run", "fixed_wing_run"])
@pytest.mark.slow
def test_builtin_vehicle_scenarios_reach_the_path_and_the_formation(which, request):
    res = request.getfixturevalue(which)
    assert res.success, res.message
    size = path_size(res.path)
    assert np.max(res.path_error[-1]) < 0.01 * size
    assert np.max(np.abs(res.coordination_error[-1])) < 0.01
    assert np.max(res.path_error[-1]) < 1e-5 * size  # in fact exponentially
    assert res.attrs["feasible"] is True and res.attrs["infeasible_first"] is None
    assert res.settling_time(1e-3 * size / 4) is not None


@pytest.mark.slow
def test_limits_are_never_exceeded(unicycle_run, fixed_wing_run):
    ex = {k: v[1] for k, v in unicycle_run.extra.items()}
    assert np.all((ex["speed_command"] >= 0) & (ex["speed_command"] <= 4.0))
    assert np.all(np.abs(ex["turn_rate_command"]) <= 8.0)
    np.testing.assert_allclose(ex["speed"], ex["speed_command"], atol=1e-12)
    ex = {k: v[1] for k, v in fixed_wing_run.extra.items()}
    assert np.all((ex["speed_command"] >= 12.0) & (ex["speed_command"] <= 25.0))
    assert np.all(np.abs(ex["roll_command"]) <= np.pi / 4 + 1e-12)
    assert np.all(np.abs(ex["climb_rate_command"]) <= 5.0 + 1e-12)
    assert np.all(np.abs(ex["turn_rate_command"]) <= 9.80665 / ex["speed_command"] + 1e-12)
    # and the motion itself (differences of the stored positions) respects them
    res = fixed_wing_run
    v = np.diff(res.position, axis=0) / np.diff(res.t)[:, None, None]
    assert np.max(np.linalg.norm(v, axis=-1)) <= 25.0 * (1 + 1e-3)
    assert np.max(np.abs(v[..., 2])) <= 5.0 * (1 + 1e-3)


@pytest.mark.slow
def test_saturated_runs_stay_within_their_limits():
    sc = load_scenario("paper-2d-unicycle", ["t_end=6", "agents.0.turn_rate_max=1.5",
                                             "agents.1.v_max=1.2"])
    with pytest.warns(UserWarning, match="infeasible"):
        res = run(sc)
    ex = {k: v[1] for k, v in res.extra.items()}
    assert np.max(np.abs(ex["turn_rate_command"][:, 0])) == pytest.approx(1.5)
    assert np.max(ex["speed_command"][:, 1]) == pytest.approx(1.2)
    assert np.all(np.abs(ex["turn_rate_command"][:, 0]) <= 1.5)
    assert np.all(ex["speed_command"][:, 1] <= 1.2)
    heading = np.unwrap(ex["heading"][:, 0])
    assert np.max(np.abs(np.diff(heading) / np.diff(res.t))) <= 1.5 * (1 + 1e-6)


@pytest.mark.slow
def test_builtin_demand_matches_the_ideal_trajectories(unicycle_run):
    """Once converged the paper's 2-D case needs up to about 2.9 m/s and 5 rad/s."""
    res = unicycle_run
    late = res.t > 8
    ex = {k: v[1] for k, v in res.extra.items()}
    assert 2.8 < np.max(ex["demand_speed"][late]) < 3.0
    assert 4.5 < np.max(np.abs(ex["demand_turn_rate"][late])) < 6.0
    np.testing.assert_allclose(ex["speed"][late], ex["demand_speed"][late], atol=1e-3)


# ----------------------------------------------------------------------------- feasibility


@pytest.mark.slow
def test_a_vehicle_too_slow_for_the_target_is_flagged(tmp_path):
    sc = load_scenario("paper-2d-unicycle", UNICYCLE_1MS)
    with pytest.warns(UserWarning, match=r"infeasible: agent 1 from t = 0 s: speed above v_max"):
        res = run(sc)
    assert res.attrs["feasible"] is False
    first = res.attrs["infeasible_first"]
    assert first["agent"] == 1 and first["t"] == 0.0 and first["reason"] == "speed above v_max"
    assert first["limit"] == 1.0 and first["value"] > 2.0 and first["duration"] > 1.0
    assert {d["agent"] for d in res.attrs["infeasibilities"]} == {1, 2}
    from coopgvf.outputs.run_data import write_results

    write_results(res, tmp_path, scenario_text=sc.source_text)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["feasible"] is False
    assert summary["infeasible_first"]["agent"] == 1
    assert summary["max_abs"]["speed_command"]["1"] == pytest.approx(1.0)


@pytest.mark.slow
def test_a_path_tighter_than_the_turn_limit_is_flagged():
    sc = load_scenario("paper-2d-unicycle", ["t_end=8", "agents.1.turn_rate_max=1"])
    with pytest.warns(UserWarning, match="agent 2 .*turn rate above turn_rate_max"):
        res = run(sc)
    first = res.attrs["infeasible_first"]
    assert first["agent"] == 2 and first["limit"] == 1.0 and first["value"] > 1.0
    # a boat at a constant 2 m/s on a circle of radius 0.5 m needs 4 rad/s
    system = VehicleSystem(GuidingField(Circle(0.5)), Static([0.0, 0.0]), positions=[[0.5, 0]],
                           thetas=[0.0], vehicles=UnicycleModel(speed=2.0, turn_rate_max=2.0))
    with pytest.warns(UserWarning, match="agent 1 from t = 0 s: turn rate above"):
        res = simulate(system, 3.0, rtol=1e-8, atol=1e-10)
    assert res.attrs["infeasible_first"]["value"] == pytest.approx(4.0, rel=1e-3)
    assert np.all(np.abs(res.extra["turn_rate_command"][1]) <= 2.0)


@pytest.mark.slow
def test_grace_period_and_short_excursions():
    # the same demand with a grace longer than the run is not flagged
    sc = load_scenario("paper-2d-unicycle",
                       [*UNICYCLE_1MS, "t_end=3", "agents.0.grace=5", "agents.1.grace=5"])
    res = run(sc)
    assert res.attrs["feasible"] is True


@pytest.mark.slow
def test_fixed_wing_too_slow_a_path_is_flagged():
    # the path needs airspeeds from 13.5 to 23.4 m/s: a minimum of 20 m/s cannot follow it
    over = [f"agents.{k}.v_min=20" for k in range(4)] + ["t_end=40"]
    with pytest.warns(UserWarning, match="speed below v_min"):
        res = run(load_scenario("paper-3d-fixed-wing", over))
    assert res.attrs["infeasible_first"]["limit"] == 20.0


# ----------------------------------------------------------------------------- scenarios


def test_vehicle_scenarios_round_trip():
    for name in ("paper-2d-unicycle", "paper-3d-fixed-wing"):
        sc = load_scenario(name)
        text = dump_scenario(sc)
        again = load_text(text)
        assert again == sc and dump_scenario(again) == text
        a, b = sc.build_system(), again.build_system()
        assert isinstance(a, VehicleSystem) and a.vehicles == b.vehicles
        np.testing.assert_array_equal(a.initial_state(), b.initial_state())


def test_agent_model_keys_are_checked():
    base = load_scenario("paper-2d").source_text
    assert 'model = "integrator"' in base  # written out like every default
    with pytest.raises(ScenarioError, match=r"agents\.0 \(agent 1\): bank_max: not a key of "
                                            r"model = 'unicycle'"):
        load_text(base, ["agents.0.model=unicycle", "agents.0.bank_max=0.5"])
    with pytest.raises(ScenarioError, match="heading: not a key of model = 'integrator'"):
        load_text(base, ["agents.0.heading=0.5"])
    with pytest.raises(ScenarioError, match=r"agents\.0\.model \(agent 1\): model 'fixed-wing' "
                                            "is 3-D only"):
        load_text(base, ["agents.0.model=fixed-wing"])
    with pytest.raises(ScenarioError, match=r"agents\.1 \(agent 2\): v_max = 1 m/s is below "
                                            "v_min = 2 m/s"):
        load_text(base, ["agents.1.model=unicycle", "agents.1.v_min=2", "agents.1.v_max=1"])
    with pytest.raises(ScenarioError, match="model"):
        load_text(base, ["agents.1.model=boat"])
    sc = load_text(base, ["agents.1.v_max=3"])  # a speed-limited integrator
    system = sc.build_system()
    assert isinstance(system, VehicleSystem)
    assert system.vehicles == (IntegratorModel(), IntegratorModel(v_max=3.0))
    assert not isinstance(load_text(base).build_system(), VehicleSystem)


def test_vehicle_models_refuse_bad_parameters():
    with pytest.raises(CoopGVFError, match="bank_max"):
        FixedWingModel(bank_max=2.0)
    with pytest.raises(CoopGVFError, match="v_min must be > 0"):
        FixedWingModel(v_min=0.0)
    with pytest.raises(CoopGVFError, match="outside"):
        UnicycleModel(v_max=2.0, speed=3.0)
    with pytest.raises(CoopGVFError, match="2-D only"):
        VehicleSystem(GuidingField(Lissajous.paper_3d()), Static([0.0, 0.0, 0.0]),
                      positions=[[1.0, 0.0, 0.0]], thetas=[0.0], vehicles=UnicycleModel())
    with pytest.raises(CoopGVFError, match="2 entries"):
        VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
                      positions=[[1.0, 0.0], [2.0, 0.0]], thetas=[0.0, 0.0],
                      vehicles=[UnicycleModel()])


def test_state_layout_keeps_theta_before_the_headings():
    base = paper2d_system()
    models = [IntegratorModel(), UnicycleModel(v_max=3.0)]
    system = VehicleSystem(base.field, base.kinematics, positions=base.positions,
                           thetas=[0.1, 0.2], formation=base.formation, k_c=1.0,
                           vehicles=models, headings=[5.0, 0.7])
    y = system.initial_state()
    assert system.state_size == len(y) == 3 + 4 + 2 + 1
    theta = system.split(y)[2]
    np.testing.assert_array_equal(theta, [0.1, 0.2])
    np.testing.assert_array_equal(system.headings_of(y)[1:], [0.7])
    assert np.isnan(system.headings_of(y)[0])
    dy = system.rhs(0.0, y)
    assert dy.shape == y.shape and np.all(np.isfinite(dy))


# ----------------------------------------------------------------------------- results


@pytest.mark.slow
def test_results_keep_the_vehicle_series_through_netcdf(tmp_path, unicycle_run):
    import xarray as xr

    from coopgvf.outputs.run_data import write_results

    res = unicycle_run
    for name in ("heading", "speed", "speed_command", "turn_rate_command", "demand_speed"):
        dims, arr, attrs = res.extra[name]
        assert dims == ("time", "agent") and arr.shape == res.theta.shape and attrs["units"]
    write_results(res, tmp_path)
    with xr.open_dataset(tmp_path / "results.nc") as ds:
        ds.load()
    assert ds["turn_rate_command"].attrs["units"] == "rad/s"
    back = SimulationResult.from_xarray(ds)
    np.testing.assert_array_equal(back.extra["heading"][1], res.extra["heading"][1])
    assert back.attrs["feasible"] is True and back.attrs["infeasible_first"] is None
    assert back.summary()["max_abs"] == res.summary()["max_abs"]
    again = SimulationResult.from_xarray(res.to_xarray())
    assert set(again.extra) == set(res.extra)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["feasible"] is True and summary["vehicle_models"] == "unicycle,unicycle"
    assert summary["max_abs"]["turn_rate_command"]["1"] <= 8.0


@pytest.mark.slow
def test_vehicle_figure(unicycle_run, fixed_wing_run, tmp_path):
    for res in (unicycle_run, fixed_wing_run):
        fig = plot_vehicle_result(res)
        fig.savefig(tmp_path / f"{res.name}.png", dpi=50)
        assert (tmp_path / f"{res.name}.png").stat().st_size > 1000
    # an aircraft's roll in degrees, positive right wing down: minus the model's roll command
    # (positive into a counter-clockwise turn, in {I})
    roll_axes = plot_vehicle_result(fixed_wing_run).axes[3]
    assert roll_axes.get_ylabel() == "roll command (deg, right wing down)"
    np.testing.assert_allclose(roll_axes.get_lines()[0].get_ydata(),
                               -np.degrees(fixed_wing_run.extra["roll_command"][1][:, 0]))


def test_aircraft_target_with_vehicles_runs_on_both_engines():
    rate = "0.01*pi/180*sin(t)"
    system = VehicleSystem(
        GuidingField(Lissajous([46.0, 23.0, 23.0], [0.1, 0.1, 0.05], [0, -np.pi / 2, 0]),
                     k=0.1, g=0.2),
        Aircraft([0, 0, 123.0], [0, 0, np.pi / 4], ["18.4", "0", "0"], [rate] * 3),
        positions=[[23.0, 0.0, 100.0]], thetas=[0.0],
        vehicles=FixedWingModel(climb_rate_max=5.0, k_psi=0.5),
    )
    runs = [simulate(system, 2.0, method="rk4", step=0.05, engine=e)
            for e in ("numpy", "compiled")]
    for res in runs:
        assert res.success and res.method == "rk4"
        assert np.all(np.isfinite(res.extra["roll_command"][1]))
    np.testing.assert_allclose(runs[1].position, runs[0].position, rtol=1e-12, atol=1e-10)


#: Whole runs of the two RK4 engines: states (positions, thetas, headings) agree to
#: ``STATE_TOL`` relative to their largest magnitude, the commands to ``COMMAND_TOL``. The
#: turn rate reads the central difference du/dt, whose round-off is about 1e-16 / 1e-5 of
#: the field: measured, the headings differ by up to 2e-12 rad and the turn-rate commands by
#: 5e-11 rad/s (positions 6e-14 relative).
STATE_TOL, COMMAND_TOL = 1e-10, 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name, t_end", [("paper-2d-unicycle", None),
                                         ("paper-3d-fixed-wing", 10.0)])
def test_vehicle_builtins_agree_on_the_two_rk4_engines(name, t_end):
    """The built-in vehicle scenarios (run with RK4): the compiled engine's run is the numpy
    engine's, states, commands and the feasibility report."""
    scenario = load_scenario(name)
    system = scenario.build_system()
    t_end = scenario.t_end if t_end is None else t_end
    kw = {"method": "rk4", "step": 0.01, "output_interval": 0.1}
    slow = simulate(system, t_end, engine="numpy", **kw)
    fast = simulate(system, t_end, engine="compiled", **kw)
    assert fast.success and slow.success
    for a, b in ((fast.position, slow.position), (fast.theta, slow.theta),
                 (fast.extra["heading"][1], slow.extra["heading"][1])):
        np.testing.assert_allclose(a, b, rtol=0, atol=STATE_TOL * np.max(np.abs(b)))
    for key in ("speed_command", "turn_rate_command", "roll_command", "climb_rate_command"):
        a, b = fast.extra[key][1], slow.extra[key][1]
        np.testing.assert_allclose(a, b, rtol=COMMAND_TOL, atol=COMMAND_TOL, equal_nan=True)
    assert fast.attrs["feasible"] == slow.attrs["feasible"]
    assert [(d["agent"], d["reason"], d["t"]) for d in fast.attrs["infeasibilities"]] == [
        (d["agent"], d["reason"], d["t"]) for d in slow.attrs["infeasibilities"]]


def test_compiled_rk4_takes_vehicle_systems_but_not_their_subclasses():
    from coopgvf.engine.compiled_rk4 import FastRK4, supports

    system = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
                           positions=[[3.0, 0.0]], thetas=[0.0],
                           vehicles=UnicycleModel(v_max=2.0))

    class Changed(VehicleSystem):
        def rhs(self, t, y):  # other dynamics: the compiled laws would be wrong
            return 2 * super().rhs(t, y)

    changed = Changed(GuidingField(Circle(1.0)), Static([0.0, 0.0]), positions=[[3.0, 0.0]],
                      thetas=[0.0], vehicles=UnicycleModel(v_max=2.0))
    plain = CooperativeSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]), [[3.0, 0.0]],
                              [0.0])
    assert supports(system) and supports(plain) and not supports(changed)
    with pytest.raises(CoopGVFError, match="all vehicle systems or all plain"):
        FastRK4([system, plain])
    assert simulate(changed, 1.0, method="rk4", step=0.1).success  # on the numpy engine


def test_unicycle_target_kinematics_shared_with_the_paper():
    tgt = Unicycle([0.0, 0.0], np.pi / 4, 1.0, "0.5*sin(t)")
    system = VehicleSystem(GuidingField(Ellipse(2.0, 1.0)), tgt, positions=[[2.0, 1.0]],
                           thetas=[0.0], vehicles=UnicycleModel(v_max=4.0))
    assert system.headings[0] == pytest.approx(
        math.atan2(*inertial_command(system.field, system.transform, [[2.0, 1.0]], [0.0],
                                     tgt.initial_state(),
                                     tgt.derivative(0.0, tgt.initial_state()))[0][0][::-1]))


@pytest.mark.filterwarnings("ignore:.*infeasible:UserWarning")  # the static target: too slow
def test_a_batch_of_vehicle_systems_is_each_run_alone():
    """simulate_batch of vehicle systems (different models, headings, winds, one static and
    one moving target) on the compiled RK4: each run is its numpy run."""
    from coopgvf.engine.simulate import simulate_batch
    from coopgvf.engine.solvers import RK4

    def system(k, target, wind):
        return VehicleSystem(
            GuidingField(Lissajous([46.0, 23.0, 23.0], [0.1, 0.1, 0.05], [0, -np.pi / 2, 0]),
                         k=0.1, g=0.2), target,
            positions=[[23.0 + k, 0.0, 100.0], [0.0, 20.0, 110.0]], thetas=[0.0, 1.0],
            vehicles=[FixedWingModel(climb_rate_max=5.0, k_psi=0.5), IntegratorModel(v_max=20)],
            headings=[0.3 * k, None], wind=wind)

    moving = Aircraft([0, 0, 123.0], [0, 0, np.pi / 4], ["18.4", "0", "0"], ["0", "0", "0.01"])
    systems = [system(0, Static([0.0, 0.0, 100.0]), None), system(1, moving, [3.0, -2.0, 0.0]),
               system(2, moving, None)]
    batch = simulate_batch(systems, 3.0, RK4(0.05), output_interval=0.5)
    for sys_, fast in zip(systems, batch, strict=True):
        slow = simulate(sys_, 3.0, RK4(0.05, engine="numpy"), output_interval=0.5)
        assert fast.success and slow.success
        np.testing.assert_allclose(fast.position, slow.position, rtol=0,
                                   atol=1e-10 * np.max(np.abs(slow.position)))
        np.testing.assert_allclose(fast.extra["heading"][1], slow.extra["heading"][1],
                                   rtol=0, atol=1e-10)
        np.testing.assert_allclose(fast.extra["roll_command"][1], slow.extra["roll_command"][1],
                                   rtol=1e-9, atol=1e-9, equal_nan=True)


# ----------------------------------------------------------------------------- demand in wind


def wind_circle_system(wind, vehicles=None, theta=0.0):
    """A horizontal circle of radius 400 m, 100 m up, flown clockwise at 40 m/s over the
    ground (``u* = (40 sin 0.1 theta, -40 cos 0.1 theta, 0)``, course rate -0.1 rad/s)."""
    path = Lissajous([400.0, 400.0, 0.0], [0.1, 0.1, 0.0], [0.0, -np.pi / 2, 0.0])
    if vehicles is None:
        vehicles = FixedWingModel(v_min=30.0, v_max=50.0, bank_max=0.6)
    start = path.evaluate(np.array([theta]))[0] + [0.0, 0.0, 100.0]
    return VehicleSystem(GuidingField(path, k=0.05, g=1 / 1600), Static([0.0, 0.0, 100.0]),
                         positions=[start], thetas=[theta], vehicles=vehicles, wind=wind)


@pytest.mark.parametrize("theta", [0.0, 7.0, 20.0, 41.0])
def test_demand_in_wind_is_the_wind_triangle_of_the_ideal_ground_velocity(theta):
    w = np.array([6.0, -4.0, 1.5])  # airspeeds 33-48 m/s: within [30, 50], unsaturated
    system = wind_circle_system(w, theta=theta)
    d = system.demand(0.0, system.initial_state())
    u = np.array([40.0 * math.sin(0.1 * theta), -40.0 * math.cos(0.1 * theta), 0.0])
    air = u - w
    psi, psi_a = math.atan2(u[1], u[0]), math.atan2(air[1], air[0])
    assert d["speed"][0] == pytest.approx(np.linalg.norm(air), rel=1e-12)
    assert d["climb_rate"][0] == pytest.approx(-1.5, rel=1e-12)  # climbing through the air
    assert d["turn_rate"][0] == pytest.approx(-0.1, rel=1e-9)  # the course's rate
    bank = math.atan(0.1 * 40.0 / (9.80665 * math.cos(psi - psi_a)))
    assert d["bank"][0] == pytest.approx(bank, rel=1e-9)
    calm = wind_circle_system(None, theta=theta).demand(0.0, system.initial_state())
    assert calm["speed"][0] == pytest.approx(40.0, rel=1e-12)
    assert calm["bank"][0] == pytest.approx(math.atan(4.0 / 9.80665), rel=1e-9)
    assert calm["climb_rate"][0] == 0.0


def test_ground_speeds_within_the_limits_need_airspeeds_beyond_them_in_wind():
    # 40 m/s over the ground, within [30, 50]; a 15 m/s tailwind at the start leaves 25 m/s
    # of airspeed (below 30 for the 6.9 s the course stays within 39.6 degrees of the wind)
    calm = simulate(wind_circle_system(None), 3.0, rtol=1e-8, atol=1e-10, output_interval=0.05)
    assert calm.attrs["feasible"] is True
    assert np.nanmax(np.abs(calm.extra["demand_speed"][1] - 40.0)) < 1e-6
    with pytest.warns(UserWarning, match="agent 1 from t = 0 s: speed below v_min"):
        res = simulate(wind_circle_system([0.0, -15.0, 0.0]), 3.0, rtol=1e-8, atol=1e-10,
                       output_interval=0.05)
    assert res.attrs["feasible"] is False
    first = res.attrs["infeasible_first"]
    assert (first["agent"], first["reason"], first["limit"]) == (1, "speed below v_min", 30.0)
    assert first["value"] == pytest.approx(25.0, rel=1e-9)
    assert first["duration"] == pytest.approx(3.0)
    # what it flies: the airspeed saturates at v_min, so that it runs ahead of the path
    ground = res.extra["speed"][1][:, 0]
    assert ground[0] == pytest.approx(45.0, rel=1e-12) and np.min(ground) > 40.5


@settings(max_examples=40, deadline=None)
@given(theta=st.floats(0.0, 2 * np.pi / 0.05), w_h=st.floats(0.5, 10.0),
       towards=st.floats(-np.pi, np.pi), wz=st.floats(-2.0, 2.0))
def test_demand_is_what_apply_wind_flies_for_the_converged_motion(theta, w_h, towards, wz):
    """On the path, heading along the field: the commands of the converged motion (the
    ground velocity u*, climbing u*_z - w_z through the air) flown by apply_wind have the
    demand's airspeed, climb rate and bank, and move at u* over the ground."""
    target = Aircraft([0, 0, 123.0], [0, 0, np.pi / 4], ["18.4", "0", "0"], ["0", "0", "0.01"])
    field = GuidingField(Lissajous([46.0, 23.0, 23.0], [0.1, 0.1, 0.05], [0, -np.pi / 2, 0]),
                         k=0.1, g=0.2)
    models = [FixedWingModel(v_min=1.0, v_max=300.0, bank_max=1.5), IntegratorModel(v_max=20.0),
              FixedWingModel(v_min=1.0, v_max=300.0, speed=30.0, bank_max=1.5)]
    wind = np.array([w_h * math.cos(towards), w_h * math.sin(towards), wz])

    def system(w):
        return VehicleSystem(field, target, positions=[[0.0, 0.0, 0.0]] * 3,
                             thetas=[theta] * 3, vehicles=models, wind=w)

    calm, windy = system(None), system(wind)
    zeta = target.initial_state()
    x_star = calm.transform.inverse(field.path.evaluate(np.full(3, theta)), zeta, 0.0)
    u = u_of(field, calm.transform, x_star, np.full(3, theta), zeta,
             target.derivative(0.0, zeta), 0.0)
    psi = np.arctan2(u[:, 1], u[:, 0])
    y = np.concatenate([zeta, x_star.ravel(), np.full(3, theta), psi[[0, 2]]])
    d, d_calm = windy.demand(0.0, y), calm.demand(0.0, y)
    c = calm.commands(0.0, y)  # the law's commands (no wind yet) at the converged state
    assert c["speed"][0] == pytest.approx(np.linalg.norm(u[0]), rel=1e-12)
    c["climb"][0] = u[0, 2] - wz
    c["speed"][0] = math.hypot(math.hypot(u[0, 0], u[0, 1]), c["climb"][0])
    windy.apply_wind(c)
    assert c["airspeed"][0] == pytest.approx(d["speed"][0], rel=1e-12)
    assert d["speed"][0] == pytest.approx(np.linalg.norm(u[0] - wind), rel=1e-12)
    assert d["climb_rate"][0] == c["climb"][0]
    np.testing.assert_allclose(c["xdot"][0], u[0], rtol=0, atol=1e-12 * np.linalg.norm(u[0]))
    assert abs(c["roll"][0]) == pytest.approx(d["bank"][0], rel=1e-9, abs=1e-12)
    # with a horizontal wind, the law's own commands at that state are those
    flat = system(wind * [1.0, 1.0, 0.0])
    assert flat.commands(0.0, y)["airspeed"][0] == pytest.approx(
        flat.demand(0.0, y)["speed"][0], rel=1e-12)
    # the integrator and the constant-speed fixed-wing keep their calm-air demands
    for key in ("speed", "turn_rate", "climb_rate", "bank"):
        np.testing.assert_array_equal(d[key][1:], d_calm[key][1:])
    assert d["turn_rate"][0] == d_calm["turn_rate"][0]


@settings(max_examples=30, deadline=None)
@given(theta=st.floats(0.0, 2 * np.pi / 0.1), dx=st.floats(-50.0, 50.0),
       v_min=st.floats(10.0, 45.0), span=st.floats(0.0, 20.0))
def test_demand_in_calm_air_is_the_ground_speed_and_the_calm_bank(theta, dx, v_min, span):
    """wind None (or zero): speed |u*|, climb u*_z, bank atan(sat(|u*|) |turn| / g0), the
    agent's own position playing no part."""
    v_max = v_min + span
    model = FixedWingModel(v_min=v_min, v_max=v_max, bank_max=0.6)
    system = wind_circle_system(None, model, theta)
    y = system.initial_state()
    y[system.kinematics.state_size] += dx  # off the path: the demand is at theta alone
    d = system.demand(0.0, y)
    zeta = system.kinematics.initial_state()
    x_star = system.transform.inverse(system.field.path.evaluate(np.array([theta])), zeta, 0.0)
    u = u_of(system.field, system.transform, x_star, [theta], zeta, np.zeros(6), 0.0)[0]
    speed = math.sqrt(u @ u)
    assert d["speed"][0] == pytest.approx(speed, rel=1e-14)
    assert d["climb_rate"][0] == pytest.approx(u[2], abs=1e-12)
    assert d["bank"][0] == pytest.approx(
        math.atan(min(max(speed, v_min), v_max) * abs(d["turn_rate"][0]) / 9.80665), rel=1e-14)
    zero = wind_circle_system([0.0, 0.0, 0.0], model, theta)
    assert zero.wind is None
    for key, value in zero.demand(0.0, y).items():
        np.testing.assert_array_equal(value, d[key])
