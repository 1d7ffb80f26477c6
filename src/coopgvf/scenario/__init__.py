"""Scenario files: TOML text validated into pydantic models that build the library's objects.

A scenario names a path (``[path]``, fixed in the target's frame), a target (``[target]``,
whose kinematics carry the frame), an optional transformation (``[transform]``), the field's
gains (``[field]``), the agents (``[[agents]]`` and ``[[edges]]``, or a generated ``[ring]``)
and the solver (``[solver]``). Numbers may be written as constant formulas (``"pi/4"``);
functions of time as formulas in ``t`` (``"0.5*sin(t)"``). Formulas are parsed by
:mod:`coopgvf.model.formula`, never evaluated as Python.

Conventions: agents are numbered from 1 in ``edges.between`` (as in plots and results); key
paths in overrides and in error messages are dotted with 0-based list indices, so
``agents.1.theta`` is agent 2, and messages add ``(agent 2)``.

Examples
--------
>>> from coopgvf.scenario import builtin_names, load_scenario
>>> builtin_names()  # doctest: +NORMALIZE_WHITESPACE
['crossing-2d', 'escort-c172', 'escort-c172-wind', 'obstacle-2d', 'paper-2d',
'paper-2d-unicycle', 'paper-3d', 'paper-3d-fixed-wing', 'ring-2d']
>>> sc = load_scenario("paper-2d", ["t_end=30", "field.k=[2, 2]"])
>>> sc.t_end, sc.field.k
(30.0, [2.0, 2.0])
"""

from coopgvf.scenario.agents import MAX_AGENTS, AgentSpec, EdgeSpec, RingSpec
from coopgvf.scenario.builtins import builtin_description, builtin_names, builtin_text
from coopgvf.scenario.dump import dump_scenario
from coopgvf.scenario.field import FieldSpec
from coopgvf.scenario.loader import load_scenario, load_text
from coopgvf.scenario.overrides import apply_overrides, parse_override
from coopgvf.scenario.scenario import Scenario
from coopgvf.scenario.solver import MAX_OUTPUT_SAMPLES, SolverSpec

__all__ = [
    "MAX_AGENTS",
    "MAX_OUTPUT_SAMPLES",
    "AgentSpec",
    "EdgeSpec",
    "FieldSpec",
    "RingSpec",
    "Scenario",
    "SolverSpec",
    "apply_overrides",
    "builtin_description",
    "builtin_names",
    "builtin_text",
    "dump_scenario",
    "load_scenario",
    "load_text",
    "parse_override",
]
