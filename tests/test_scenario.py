"""Scenario files: loading, overrides, built-ins, round trips and every refusal."""

from __future__ import annotations

import json
import math
import time
import warnings

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coopgvf.engine.solvers import RK4, Adaptive
from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.model.formation import Formation
from coopgvf.model.paths import Ellipse, ExpressionPath, Helix, Line, Lissajous, SplinePath, Trefoil
from coopgvf.model.targets import Aircraft, Prescribed, Static, Unicycle
from coopgvf.model.transforms import ExpressionTransform
from coopgvf.scenario import (
    Scenario,
    apply_overrides,
    builtin_description,
    builtin_names,
    builtin_text,
    dump_scenario,
    load_scenario,
    load_text,
    parse_override,
)
from coopgvf.scenario.runner import run

PAPER_2D = """\
name = "paper-2d"
description = "Simulation 1 of the paper: two robots on an ellipse carried by a unicycle"
dimension = 2
t_end = 15.0

[path]
kind = "ellipse"
a = 2.0
b = 1.0

[target]
kind = "unicycle"
position = [0.0, 0.0]
heading = "pi/4"
speed = "1"
turn_rate = "0.5*sin(t)"

[field]
k = [1.0, 1.0]
g = 1.0
k_c = 1.0

[[agents]]
position = [2.0, 1.0]
theta = 0.0

[[agents]]
position = [1.0, -2.0]
theta = 0.0

[[edges]]
between = [1, 2]
delta = "pi/4"

[solver]
method = "DOP853"
rtol = 1e-10
atol = 1e-12
"""


def replaced(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def refused(text_or_data, *overrides, match: str, error=ScenarioError):
    """Load and expect ``error`` whose message matches ``match``; return the message."""
    text = text_or_data if isinstance(text_or_data, str) else tomli_w.dumps(text_or_data)
    with pytest.raises(error, match=match) as info:
        load_text(text, overrides)
    return str(info.value)


# ----------------------------------------------------------------------------- the paper's file


def test_paper_2d_loads_exactly_as_written():
    assert builtin_text("paper-2d") == PAPER_2D
    sc = load_text(PAPER_2D)
    assert sc == load_scenario("paper-2d")
    assert (sc.name, sc.dimension, sc.t_end) == ("paper-2d", 2, 15.0)
    assert sc.path.kind == "ellipse" and (sc.path.a, sc.path.b) == (2.0, 1.0)
    assert sc.target.kind == "unicycle"
    assert sc.target.heading == pytest.approx(math.pi / 4, abs=1e-15)
    assert sc.target.speed == "1" and sc.target.turn_rate == "0.5*sin(t)"
    assert sc.field.k == [1.0, 1.0] and sc.field.g == 1.0 and sc.field.k_c == 1.0
    assert [a.position for a in sc.agents] == [[2.0, 1.0], [1.0, -2.0]]
    assert sc.edges[0].between == [1, 2]
    assert sc.edges[0].delta == pytest.approx(math.pi / 4, abs=1e-15)
    assert (sc.solver.method, sc.solver.rtol, sc.solver.atol) == ("DOP853", 1e-10, 1e-12)
    assert sc.transform is None and sc.ring is None


def test_paper_2d_builds_the_right_objects():
    system = load_text(PAPER_2D).build_system()
    assert isinstance(system.kinematics, Unicycle)
    assert isinstance(system.field.path, Ellipse)
    assert (system.field.path.a, system.field.path.b) == (2.0, 1.0)
    np.testing.assert_allclose(system.kinematics.initial_state(), [0, 0, math.pi / 4])
    assert system.kinematics.turn_rate(math.pi / 2) == pytest.approx(0.5)
    assert system.n_agents == 2
    np.testing.assert_array_equal(system.positions, [[2.0, 1.0], [1.0, -2.0]])
    assert isinstance(system.formation, Formation)
    assert system.formation.edges == ((1, 2),)
    np.testing.assert_allclose(system.formation.offsets, [math.pi / 4])
    assert system.k_c == 1.0
    kwargs = load_text(PAPER_2D).simulate_kwargs()
    assert kwargs == {
        "t_end": 15.0,
        "solver": Adaptive("DOP853", rtol=1e-10, atol=1e-12),
        "output_interval": None,
        "name": "paper-2d",
        "time_limit": None,
    }


def test_paper_2d_converges():
    result = run(load_text(PAPER_2D))
    assert result.success, result.message
    assert result.t[-1] == pytest.approx(15.0)
    assert np.max(result.path_error[-1]) < 1e-5
    assert np.max(np.abs(result.coordination_error[-1])) < 1e-4


def test_paper_3d_values():
    sc = load_scenario("paper-3d")
    system = sc.build_system()
    path = system.field.path
    assert isinstance(path, Lissajous) and isinstance(system.kinematics, Aircraft)
    theta = np.linspace(-3, 9, 13)
    np.testing.assert_allclose(
        path.evaluate(theta), Lissajous.paper_3d().evaluate(theta), atol=1e-15
    )
    np.testing.assert_allclose(system.kinematics.initial_state(), [0, 0, 1, 0, 0, math.pi / 4])
    assert system.kinematics.body_velocity[0](math.pi / 2) == pytest.approx(1.1)
    assert system.kinematics.body_rates[2](math.pi / 2) == pytest.approx(0.01 * math.pi / 180)
    np.testing.assert_array_equal(system.positions, [[1, 0, 0], [1, 1, 0], [-1, 0, 0], [1, 0, 2]])
    assert system.formation.edges == ((1, 2), (2, 3), (3, 4))
    np.testing.assert_allclose(system.formation.offsets, [math.pi / 6] * 3)
    assert (sc.field.k, sc.field.g, sc.field.k_c, sc.t_end) == ([1.0] * 3, 1.0, 5.0, 20.0)


def test_ring_2d_generates_a_ring():
    sc = load_scenario("ring-2d")
    system = sc.build_system()
    assert system.n_agents == 12 and system.formation.n_edges == 12
    offsets = system.formation.offsets
    np.testing.assert_allclose(offsets[:-1], 2 * np.pi / 12)
    assert offsets.sum() == pytest.approx(0.0, abs=1e-12)
    distance = np.linalg.norm(system.positions - [0.0, 0.0], axis=1)
    assert np.all(distance <= 3.0) and len(np.unique(distance)) == 12
    # seeded: the same positions every time, other positions for another seed
    again = load_scenario("ring-2d").build_system().positions
    np.testing.assert_array_equal(system.positions, again)
    other = load_scenario("ring-2d", ["ring.seed=1"]).build_system().positions
    assert not np.allclose(other, system.positions)
    assert (sc.solver.method, sc.solver.step, sc.solver.output_interval) == ("rk4", 0.01, 0.1)


def test_ring_positions_in_a_ball_around_the_target():
    data = {
        "name": "ring-3d",
        "dimension": 3,
        "t_end": 1.0,
        "path": {"kind": "trefoil"},
        "target": {"kind": "static", "position": [5.0, -1.0, 2.0]},
        "field": {"k_c": 1.0},
        "ring": {"agents": 200, "radius": 0.5},
    }
    system = load_text(tomli_w.dumps(data)).build_system()
    distance = np.linalg.norm(system.positions - [5.0, -1.0, 2.0], axis=1)
    assert np.all(distance <= 0.5) and np.max(distance) > 0.4
    # uniform in the ball: a quarter of the volume lies within radius 0.5 / 4**(1/3)
    assert np.mean(distance < 0.5 / 4 ** (1 / 3)) == pytest.approx(0.25, abs=0.1)


# ----------------------------------------------------------------------------- built-ins


def test_builtin_names_and_descriptions():
    assert builtin_names() == [
        "crossing-2d", "escort-c172", "escort-c172-wind", "obstacle-2d", "paper-2d",
        "paper-2d-unicycle", "paper-3d",
        "paper-3d-fixed-wing",
        "ring-2d"
    ]
    for name in builtin_names():
        assert builtin_description(name)
        assert "\n" not in builtin_description(name)
    with pytest.raises(ScenarioError, match=r"paper-2d, paper-2d-unicycle, paper-3d, ") as info:
        builtin_text("paper-4d")
    assert "did you mean 'paper-2d'" in str(info.value) or "paper-3d" in str(info.value)
    with pytest.raises(ScenarioError, match=r"built-ins: .*paper-2d"):
        load_scenario("no-such-scenario")


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d", "ring-2d"])
def test_builtin_round_trip(name):
    sc = load_scenario(name)
    text = dump_scenario(sc)
    again = load_text(text)
    assert again == sc
    assert dump_scenario(again) == text
    assert sc.source_text == text
    np.testing.assert_array_equal(
        again.build_system().initial_state(), sc.build_system().initial_state()
    )


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d", "ring-2d"])
def test_builtin_runs_briefly(name):
    result = run(load_scenario(name, ["t_end=0.5"]))
    assert result.success, result.message
    assert result.t[-1] == pytest.approx(0.5)
    assert result.name == name


def test_load_scenario_from_a_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(replaced(PAPER_2D, 'name = "paper-2d"', 'name = "mine"'))
    assert load_scenario(path).name == "mine"
    assert load_scenario(str(path), ["t_end=3"]).t_end == 3.0
    with pytest.raises(ScenarioError, match="no scenario file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="is not a file"):
        load_scenario(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("t_end = [")
    with pytest.raises(ScenarioError, match=r"bad\.toml: invalid TOML.*line 1"):
        load_scenario(bad)


# ----------------------------------------------------------------------------- overrides


def test_overrides():
    assert load_scenario("paper-2d", ["t_end=30"]).t_end == 30.0
    assert load_scenario("paper-2d", ["t_end=2*pi"]).t_end == pytest.approx(2 * math.pi)
    sc = load_scenario("paper-2d", ["solver.method=rk4", "solver.step=0.01"])
    assert (sc.solver.method, sc.solver.step) == ("rk4", 0.01)
    assert sc.simulate_kwargs()["solver"] == RK4(0.01)
    assert load_scenario("paper-2d", ["field.k=[2, 2]"]).field.k == [2.0, 2.0]
    sc = load_scenario("paper-2d", ["target.turn_rate=0.2*sin(t)"])
    assert sc.target.turn_rate == "0.2*sin(t)"
    assert sc.build_system().kinematics.turn_rate(math.pi / 2) == pytest.approx(0.2)
    sc = load_scenario("paper-2d", ["agents.1.theta=0.5", "path.a=3", "name=other"])
    assert (sc.agents[0].theta, sc.agents[1].theta) == (0.0, 0.5)
    assert (sc.path.a, sc.name) == (3.0, "other")
    assert load_scenario("paper-2d", ["solver.method = RK45"]).solver.method == "RK45"
    assert load_scenario("paper-2d", ['name="quoted"']).name == "quoted"
    # a missing table is created; the ring override replaces the agents of paper-2d
    sc = load_scenario("paper-2d", ["agents=[]", "edges=[]", "ring.agents=5"])
    assert sc.build_system().n_agents == 5


def test_ring_override_gives_that_many_agents_and_edges():
    system = load_scenario("ring-2d", ["ring.agents=50"]).build_system()
    assert system.n_agents == 50
    assert system.formation.n_edges == 50
    assert system.formation.offsets.sum() == pytest.approx(0.0, abs=1e-9)


def test_override_source_text_reflects_overrides():
    sc = load_scenario("paper-2d", ["t_end=30", "target.turn_rate=0.2*sin(t)"])
    assert "t_end = 30.0" in sc.source_text
    assert 'turn_rate = "0.2*sin(t)"' in sc.source_text
    assert load_text(sc.source_text) == sc


def test_parse_override():
    assert parse_override("a.b=1") == (["a", "b"], 1)
    assert parse_override("a=true") == (["a"], True)
    assert parse_override("a=[1, 2.5]") == (["a"], [1, 2.5])
    assert parse_override("a=pi/6") == (["a"], "pi/6")
    assert parse_override("a=x=y") == (["a"], "x=y")
    assert parse_override("a={kind = 'circle', radius = 1}") == (
        ["a"],
        {"kind": "circle", "radius": 1},
    )
    assert apply_overrides({"x": {"y": 1}}, "x.y=2") == {"x": {"y": 2}}


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("noequals", r"bad override 'noequals': expected KEY=VALUE"),
        ("=3", "bad override '=3'"),
        ("  = 3", "bad override"),
        ("a..b=1", "bad override 'a..b=1'"),
        ("field.=1", "bad override"),
        ("agents.7.theta=1", r"agents has 2 entries \(indices 0..1\)"),
        ("agents.x.theta=1", "agents is a list"),
        ("t_end.x=1", "t_end is not a table"),
        ("ring.0.x=1", "no list 'ring'"),
        ("t_end=1\nname = 'x'", "single TOML value"),
    ],
)
def test_bad_overrides(override, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario("paper-2d", [override])


def test_override_of_unknown_key_is_caught_by_validation():
    refused(
        PAPER_2D,
        "target.speeed=2",
        match=r"unknown key 'speeed' in target "
        r"\(did you mean 'speed'\?\)",
    )
    refused(PAPER_2D, "solver.stepp=0.1", match=r"did you mean 'step'")


# ----------------------------------------------------------------------------- refusals


def test_toml_syntax_error_names_line_and_column():
    text = replaced(PAPER_2D, "b = 1.0", "b = = 1.0")
    msg = refused(text, match="invalid TOML")
    assert "line 9" in msg and "column" in msg
    refused("name = 'x'\nname = 'y'\n", match=r"invalid TOML.*line 2")
    refused("[" * 5000, match="invalid TOML")


def test_unknown_keys_with_suggestions():
    refused(
        replaced(PAPER_2D, 'speed = "1"', 'speeed = "1"'),
        match=r"^<text>: unknown key 'speeed' in target \(did you mean 'speed'\?\)",
    )
    refused(
        replaced(PAPER_2D, "[field]", "[feild]"),
        match=r"unknown key 'feild' in the scenario \(did you mean 'field'\?\)",
    )
    refused(
        replaced(PAPER_2D, "theta = 0.0\n\n[[agents]]", "thetta = 0.0\n\n[[agents]]"),
        match=r"unknown key 'thetta' in agents\.0 \(agent 1\) \(did you mean 'theta'\?\)",
    )
    refused(
        replaced(PAPER_2D, "b = 1.0", "b = 1.0\nzzz = 1"),
        match=r"unknown key 'zzz' in path \(kind 'ellipse'\); its keys are kind, a, b",
    )
    refused(
        PAPER_2D,
        "path.kind=elipse",
        match=r"path\.kind: unknown kind 'elipse' "
        r"\(did you mean 'ellipse'\?\)",
    )
    refused(PAPER_2D, "transform.kind=rigidd", match=r"transform\.kind: unknown kind 'rigidd'")


def test_missing_required_keys():
    refused(
        replaced(PAPER_2D, "a = 2.0\n", ""),
        match=r"missing required key 'a' in path \(kind 'ellipse'\)",
    )
    refused(replaced(PAPER_2D, "dimension = 2\n", ""), match="missing required key 'dimension'")
    refused(
        replaced(PAPER_2D, 'kind = "unicycle"\n', ""), match="missing required key 'kind' in target"
    )
    refused(
        replaced(PAPER_2D, 'speed = "1"\n', ""),
        match=r"missing required key 'speed' in target \(kind 'unicycle'\)",
    )
    refused(
        PAPER_2D,
        "transform.kind=expression",
        match="missing required key 'components' in transform",
    )


def test_wrong_types():
    refused(
        PAPER_2D,
        "t_end=[15]",
        match=r"t_end: expected a number or a formula string, "
        r"got a list",
    )
    refused(PAPER_2D, "t_end=true", match="t_end: expected a number.*boolean")
    refused(PAPER_2D, "path.a=two", match=r"path\.a: unknown symbol 'two'")
    refused(PAPER_2D, "path=3", match="path: must be a table, got 3")
    refused(PAPER_2D, "transform=3", match="transform: must be a table, got 3")
    refused(PAPER_2D, "agents=3", match=r"agents: must be a list")
    refused(PAPER_2D, "name=3", match="name: must be a valid string")
    refused(
        PAPER_2D,
        "edges.0.between=[1.0, 2]",
        match=r"edges\.0\.between\.0 \(edge 1\): must be a valid integer, got 1\.0",
    )
    refused(PAPER_2D, "edges.0.between=[1, 2, 3]", match=r"must be two agent numbers")
    refused(PAPER_2D, "field.direction=true", match=r"field\.direction: expected a number")
    refused(PAPER_2D, "field.direction=2", match=r"field\.direction: must be 1 or -1, got 2")
    refused(PAPER_2D, "dimension=4", match="dimension: must be 2 or 3")
    refused(PAPER_2D, "solver.method=RK5", match=r"solver\.method: unknown method 'RK5'")
    refused(PAPER_2D, "target.speed=[1]", match=r"target\.speed: expected a number")
    refused(PAPER_2D, "target.speed=x", match=r"target\.speed: unknown symbol 'x'")


def test_vectors_of_the_wrong_length():
    refused(
        PAPER_2D,
        "target.position=[0, 0, 0]",
        match=r"target\.position: must have 2 entries in a 2-D scenario, got 3",
    )
    refused(
        PAPER_2D,
        "agents.1.position=[1]",
        match=r"agents\.1\.position \(agent 2\): must have 2 entries in a 2-D scenario",
    )
    refused(PAPER_2D, "field.k=[1, 1, 1]", match=r"field\.k: must have 2 entries")
    refused(PAPER_2D, "path.center=[0, 0, 0]", match=r"path\.center: must have 2 entries")
    three_d = load_scenario("paper-3d")
    assert three_d.dimension == 3
    refused(
        builtin_text("paper-3d"),
        "target.body_rates=[0, 0]",
        match=r"target\.body_rates: must have 3 entries in a 3-D scenario, got 2",
    )
    refused(
        builtin_text("paper-3d"),
        "path.phase=[0, 0]",
        match=r"path\.phase: must have 3 entries in a 3-D scenario, got 2",
    )


def test_dimension_mismatches():
    # a 2-D path and 2-D agents with a 3-D target
    refused(
        PAPER_2D,
        "target={kind='aircraft', position=[0,0,1], body_velocity=[1,0,0]}",
        match=r"target: kind 'aircraft' is 3-D only, but the scenario is 2-D",
    )
    refused(PAPER_2D, "dimension=3", match=r"path: kind 'ellipse' is 2-D only.*3-D")
    # a unicycle in 3-D
    text = replaced(builtin_text("paper-3d"), 'kind = "aircraft"', 'kind = "unicycle"')
    refused(
        text,
        "target={kind='unicycle', position=[0,0,1], speed=1}",
        match=r"target: kind 'unicycle' is 2-D only, but the scenario is 3-D",
    )
    refused(
        PAPER_2D,
        "target={kind='prescribed', state=['t', '0', '0', '0', '0', '0']}",
        match=r"target\.state: must have 3 entries in a 2-D scenario, got 6",
    )
    refused(
        PAPER_2D,
        "target={kind='static', position=[0, 0], attitude=[0, 0, 0]}",
        match=r"target\.attitude: must be one heading",
    )


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ("field.k=-1", r"field\.k: must be positive \(> 0\), got -1"),
        ("field.k=[1, 0]", r"field\.k: must be positive"),
        ("field.k=inf", r"field\.k: must be a finite number, got inf"),
        ("field.k=nan", r"field\.k: must be a finite number, got nan"),
        ("field.g=0", r"field\.g: must be positive"),
        ("field.g=-inf", r"field\.g: must be a finite number"),
        ("field.g_x=-2", r"field\.g_x: must be positive"),
        ("field.k_c=-1", r"field\.k_c: must be >= 0, got -1"),
        ("field.k_c=1e400", r"field\.k_c: must be a finite number"),
        ("path.a=-2", r"path\.a: must be positive"),
        ("edges.0.weight=0", r"edges\.0\.weight \(edge 1\): must be positive"),
        ("edges.0.delta=1/0", r"edges\.0\.delta \(edge 1\): division by zero"),
        ("target.heading=log(0)", r"target\.heading:"),
        ("solver.rtol=0", r"solver\.rtol: must be positive"),
        ("t_end=0", r"t_end: must be positive"),
        ("t_end=-15", r"t_end: must be positive"),
        ("t_end=inf", r"t_end: must be a finite number"),
        ("t_end=-pi", r"t_end: must be positive"),
    ],
)
def test_bad_numbers(override, match):
    refused(PAPER_2D, override, match=match)


def test_g_above_one_warns():
    with pytest.warns(UserWarning, match=r"0 < g <= 1"):
        sc = load_scenario("paper-2d", ["field.g=2"])
    assert sc.field.g == 2.0
    with pytest.warns(UserWarning, match="paper's sufficient bound"):
        assert load_text(sc.source_text) == sc


def test_solver_settings_against_the_run():
    refused(PAPER_2D, "solver.method=rk4", match=r"solver\.step: method 'rk4' needs a step")
    refused(
        PAPER_2D,
        "solver.method=rk4",
        "solver.step=20",
        match=r"solver\.step: 20 s is larger than the run \(t_end = 15 s\)",
    )
    refused(PAPER_2D, "solver.step=0", match=r"solver\.step: must be positive")
    refused(
        PAPER_2D,
        "solver.output_interval=16",
        match=r"solver\.output_interval: 16 s is "
        r"larger than the run",
    )
    refused(
        builtin_text("ring-2d"),
        "solver.output_interval=0.015",
        match=r"whole multiple of solver\.step",
    )


def test_huge_output_is_refused_quickly():
    start = time.perf_counter()
    refused(
        PAPER_2D,
        "t_end=1e9",
        "solver.output_interval=1e-3",
        match=r"solver\.output_interval: .* would store 1e\+12 samples",
    )
    refused(PAPER_2D, "t_end=1e9", match=r"\(the default\) would store")
    refused(builtin_text("ring-2d"), "t_end=1e9", match="would store")
    assert time.perf_counter() - start < 2.0
    load_scenario("paper-2d", ["t_end=1e4"])  # 1e6 samples at the default interval: allowed


def _agents(*positions):
    return "".join(f"\n[[agents]]\nposition = {list(p)}\n" for p in positions)


def _edges(*edges):
    return "".join(f"\n[[edges]]\nbetween = [{i}, {j}]\ndelta = {d}\n" for i, j, d in edges)


HEAD = PAPER_2D.split("[[agents]]")[0] + "[solver]\nmethod = 'DOP853'\n"


def test_graph_refusals():
    four = _agents((2, 1), (1, -2), (0, 1), (1, 1))
    refused(
        HEAD + four + _edges((1, 2, 0), (3, 4, 0)),
        match=r"edges: the communication graph is disconnected: 2 components \{1, 2\}; "
        r"\{3, 4\}",
    )
    refused(HEAD + four + _edges((1, 2, 0), (2, 2, 0), (3, 4, 0)), match=r"edges: .*self-loop")
    refused(HEAD + four + _edges((1, 5, 0)), match=r"edges: edge 1-5 names unknown agent 5")
    three = _agents((2, 1), (1, -2), (0, 1))
    refused(
        HEAD + three + _edges((1, 2, 1), (2, 3, 1), (3, 1, 1)),
        match=r"edges: offsets around the cycle .* add up to -?3",
    )
    load_text(HEAD + three + _edges((1, 2, 1), (2, 3, 1), (3, 1, -2)))  # consistent
    refused(HEAD + three, match=r"edges: 3 agents with field\.k_c = 1 > 0 need a communication")
    sc = load_text(HEAD + three, ["field.k_c=0"])  # no coordination, no graph needed
    assert sc.build_system().formation is None
    refused(HEAD, match=r"agents: no agents")


def test_ring_refusals():
    ring = builtin_text("ring-2d")
    refused(ring, "ring.agents=0", match=r"ring\.agents: must be greater than or equal to 1")
    refused(ring, "ring.agents=2.5", match=r"ring\.agents: must be a valid integer")
    refused(ring, "ring.agents=10000000", match=r"ring\.agents: must be less than or equal")
    refused(ring, "ring.seed=-1", match=r"ring\.seed")
    refused(ring, "ring.radius=0", match=r"ring\.radius: must be positive")
    refused(
        ring,
        "path={kind='line', point=[0, 0], direction=[1, 0]}",
        match=r"ring: .*the path \(kind 'line'\) is open",
    )
    refused(
        ring,
        "path={kind='expression', x='cos(theta)', y='sin(theta)'}",
        match=r"ring: .*closed path \(or give path\.period\)",
    )
    load_text(ring, ["path={kind='expression', x='cos(theta)', y='sin(theta)', period='2*pi'}"])
    refused(PAPER_2D, "ring.agents=4", match=r"ring: \[ring\] generates the agents")
    assert load_scenario("ring-2d", ["ring.agents=1"]).build_system().n_agents == 1


def test_hostile_formulas_execute_nothing(tmp_path):
    marker = tmp_path / "pwned"
    hostile = f"__import__('os').system('touch {marker}')"
    with pytest.raises(CoopGVFError, match=r"target\.turn_rate"):
        load_scenario("paper-2d", [f"target.turn_rate={hostile}"])
    text = replaced(PAPER_2D, 'turn_rate = "0.5*sin(t)"', f'turn_rate = "{hostile}"')
    refused(text, match=r"target\.turn_rate: .*not allowed")
    refused(PAPER_2D, f"target.heading={hostile}", match=r"target\.heading")
    refused(
        PAPER_2D,
        "path={kind='expression', x='cos(theta).__class__', y='sin(theta)'}",
        match=r"path\.x",
    )
    refused(
        PAPER_2D,
        "transform={kind='expression', components=['x', 'open(\"/etc/passwd\")']}",
        match=r"transform",
    )
    refused(PAPER_2D, "target.turn_rate=9**9**9", match=r"target\.turn_rate: .*too large")
    assert not marker.exists()


# ----------------------------------------------------------------------------- every kind


def _scenario(dimension, path, target, **extra):
    n = dimension
    data = {
        "name": "kinds",
        "dimension": n,
        "t_end": 0.2,
        "path": path,
        "target": target,
        "agents": [{"position": [1.0] * n}, {"position": [0.5] * n, "theta": "pi"}],
        "edges": [{"between": [1, 2], "delta": 0.5}],
        "field": {"k_c": 1.0},
    }
    data.update(extra)
    return tomli_w.dumps(data)


STATIC_2D = {"kind": "static", "position": [0.0, 0.0]}
STATIC_3D = {"kind": "static", "position": [0.0, 0.0, 0.0], "attitude": [0.0, 0.1, 0.2]}


@pytest.mark.parametrize(
    ("dimension", "path", "target", "path_type", "target_type"),
    [
        (2, {"kind": "line", "point": [0, 0], "direction": [1, "1/2"]}, STATIC_2D, Line, Static),
        (3, {"kind": "line", "point": [0, 0, 0], "direction": [1, 0, 0]}, STATIC_3D, Line, Static),
        (2, {"kind": "circle", "radius": 2}, {**STATIC_2D, "attitude": "pi/3"}, Ellipse, Static),
        (
            2,
            {"kind": "lissajous", "amplitude": [1, 1], "frequency": [1, 2]},
            STATIC_2D,
            Lissajous,
            Static,
        ),
        (2, {"kind": "trefoil", "scale": 0.5}, STATIC_2D, Trefoil, Static),
        (3, {"kind": "trefoil"}, STATIC_3D, Trefoil, Static),
        (2, {"kind": "lemniscate", "a": 2}, STATIC_2D, type(None), Static),
        (2, {"kind": "figure-eight"}, STATIC_2D, type(None), Static),
        (3, {"kind": "helix", "radius": 2, "pitch": 0.5}, STATIC_3D, Helix, Static),
        (
            2,
            {"kind": "expression", "x": "2*cos(theta)", "y": "sin(theta)", "period": "2*pi"},
            {"kind": "prescribed", "state": ["0.5*t", 0, "0.1*t"]},
            ExpressionPath,
            Prescribed,
        ),
        (
            3,
            {"kind": "expression", "x": "cos(theta)", "y": "sin(theta)", "z": 0.5},
            {"kind": "prescribed", "state": ["t", 0, 0, 0, 0, "0.1*sin(t)"]},
            ExpressionPath,
            Prescribed,
        ),
        (
            2,
            {"kind": "spline", "waypoints": [[1, 0], [0, 1], [-1, 0], [0, -1]], "closed": True},
            STATIC_2D,
            SplinePath,
            Static,
        ),
        (
            3,
            {"kind": "spline", "waypoints": [[0, 0, 0], [1, 1, 1], [2, 0, 1]]},
            {"kind": "aircraft", "position": [0, 0, 0], "body_velocity": [1, 0, "0.1*cos(t)"]},
            SplinePath,
            Aircraft,
        ),
    ],
)
def test_every_kind_builds_runs_and_round_trips(dimension, path, target, path_type, target_type):
    sc = load_text(_scenario(dimension, path, target))
    system = sc.build_system()
    if path_type is not type(None):
        assert isinstance(system.field.path, path_type)
    assert system.field.path.dim == dimension
    assert isinstance(system.kinematics, target_type)
    assert load_text(dump_scenario(sc)) == sc
    result = run(sc)
    assert result.success, result.message


def test_expression_transform():
    # the rigid frame written as formulas: the run must match the built-in rigid frame
    transform = {
        "kind": "expression",
        "components": [
            "(x - x_d)*cos(psi) + (y - y_d)*sin(psi)",
            "-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)",
        ],
        "max_condition": 1e6,
    }
    sc = load_scenario("paper-2d", ["t_end=0.5", "transform=" + _inline(transform)])
    assert sc.transform.kind == "expression"
    assert load_text(dump_scenario(sc)) == sc
    result = run(sc)
    assert result.success, result.message
    assert isinstance(result.transform, ExpressionTransform)
    assert result.transform.zeta_names == ("x_d", "y_d", "psi")
    assert result.transform.max_condition == 1e6
    rigid = run(load_scenario("paper-2d", ["t_end=0.5"]))
    np.testing.assert_allclose(result.position, rigid.position, atol=1e-8)
    refused(
        PAPER_2D,
        "transform=" + _inline({**transform, "components": ["x"]}),
        match=r"transform\.components: must have 2 entries",
    )
    refused(
        PAPER_2D,
        "transform=" + _inline({**transform, "components": ["x + roll", "y"]}),
        match=r"transform: .*unknown symbol 'roll'",
    )
    refused(
        PAPER_2D,
        "transform=" + _inline({**transform, "max_condition": -1}),
        match=r"transform\.max_condition: must be positive",
    )
    # the default kind: an empty [transform] is the rigid frame
    assert load_scenario("paper-2d", ["transform={}"]).transform.kind == "rigid"


def _inline(table: dict) -> str:
    """A TOML inline table (the value of an override)."""
    return "{" + ", ".join(f"{k} = {json.dumps(v)}" for k, v in table.items()) + "}"


def test_expression_path_needs_z_exactly_in_3d():
    static3 = {"kind": "static", "position": [0.0, 0.0, 0.0]}
    refused(
        _scenario(3, {"kind": "expression", "x": "cos(theta)", "y": "sin(theta)"}, static3),
        match=r"path: missing required key 'z' in a 3-D scenario",
    )
    refused(
        _scenario(
            2, {"kind": "expression", "x": "cos(theta)", "y": "sin(theta)", "z": 1}, STATIC_2D
        ),
        match=r"path\.z: a 2-D scenario has no z component",
    )
    refused(
        _scenario(2, {"kind": "expression", "x": "cos(t)", "y": "sin(theta)"}, STATIC_2D),
        match=r"path\.x: unknown symbol 't'",
    )


def test_library_refusals_name_their_section():
    refused(
        _scenario(2, {"kind": "line", "point": [0, 0], "direction": [0, 0]}, STATIC_2D),
        match=r"path: direction of a line must be non-zero",
    )
    refused(
        _scenario(2, {"kind": "spline", "waypoints": [[0, 0], [1, 1]], "closed": True}, STATIC_2D),
        match=r"path: a closed spline needs at least 3 (distinct )?waypoints",
    )
    refused(
        _scenario(2, {"kind": "spline", "waypoints": [[0, 0], [1, 1, 1]]}, STATIC_2D),
        match=r"path\.waypoints\.1: must have 2 entries",
    )


def test_models_are_frozen_and_strict():
    sc = load_scenario("paper-2d")
    with pytest.raises(Exception, match="frozen"):
        sc.t_end = 3.0  # type: ignore[misc]
    assert isinstance(sc, Scenario)


# ----------------------------------------------------------------------------- fuzzing

_VALUES = st.one_of(
    st.text(max_size=12),
    st.sampled_from(
        [
            "-1",
            "0",
            "1e400",
            "nan",
            "inf",
            "[]",
            "[1, 2, 3]",
            '"pi/4"',
            "true",
            "{}",
            "'x'",
            "[[1]]",
            "1e9",
            "-pi",
            '"__import__(1)"',
            "{a = 1}",
        ]
    ),
    st.integers(-(10**20), 10**20).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


@st.composite
def mutated_paper(draw):
    lines = PAPER_2D.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        k = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["delete", "duplicate", "value", "key", "line"]))
        if action == "delete":
            del lines[k]
        elif action == "duplicate":
            lines.insert(k, lines[k])
        elif action == "value" and "=" in lines[k]:
            key = lines[k].split("=")[0]
            lines[k] = f"{key}= {draw(_VALUES)}"
        elif action == "key" and "=" in lines[k]:
            lines[k] = f"{draw(st.text(max_size=8))} ={lines[k].split('=', 1)[1]}"
        else:
            lines.insert(k, draw(st.text(max_size=30)))
        if not lines:
            break
    return "\n".join(lines)


def _loads_or_refuses(text: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # g > 1 warns
        try:
            sc = load_text(text)
        except CoopGVFError:
            return
    assert isinstance(sc, Scenario)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.text(max_size=200), mutated_paper()))
def test_fuzz_load_text_only_raises_library_errors(text):
    _loads_or_refuses(text)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.text(max_size=20), max_size=3))
def test_fuzz_overrides_only_raise_library_errors(overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        try:
            load_text(PAPER_2D, overrides)
        except CoopGVFError:
            pass
