"""Pydantic models of a scenario file, and how each section builds the library's objects.

Every model forbids unknown keys; the variants of ``[path]``, ``[target]`` and ``[transform]``
are discriminated unions on ``kind``. Validation happens in three layers:

1. field by field: numbers may be numbers or constant formula strings (``"pi/4"``, evaluated
   with :func:`coopgvf.model.formula.constant`, never ``eval``); functions of time stay as given
   (numbers or formula strings in ``t``, parsed once here to refuse bad text early);
   non-finite numbers and non-positive gains are refused;
2. across sections (:meth:`Scenario._check`): kinds and vector lengths against
   ``dimension``, agents against ``[ring]``, solver settings against ``t_end``;
3. by building the library objects once (:meth:`Scenario.build_system`), so that the
   library's own checks (connected graph, consistent cycle offsets, closed path for a ring)
   refuse a scenario at load time rather than when it runs.

Key paths in messages use the dotted syntax of overrides, with 0-based list indices:
``agents.1.position`` is the second ``[[agents]]`` table, i.e. agent 2, and messages add
``(agent 2)`` to say so; likewise ``edges.0.delta (edge 1)``.
"""

# The models live in sub-modules, one section each; their public names are gathered here,
# so ``coopgvf.scenario.models`` is the one namespace of the models and of their annotated
# value types (docs/gen_pages.py walks it for the scenario reference):
#   base           key_path (messages) and the base classes of the models
#   values         the annotated number and formula types (Number, TimeValue, ...), validators
#   paths          [path]: LinePath, CirclePath, ..., SplinePathSpec and PathSpec
#   targets        [target]: StaticTarget, UnicycleTarget, AircraftTarget, PrescribedTarget
#   transforms     [transform]: RigidTransform, ExpressionTransformSpec and TransformSpec
#   field          [field]: FieldSpec
#   agents         [[agents]], [[edges]], [ring]: AgentSpec, EdgeSpec, RingSpec, MAX_AGENTS
#   solver         [solver]: SolverSpec, METHODS, MAX_OUTPUT_SAMPLES
#   communication  [communication]: CommunicationSpec, DropoutSpec, TopologySpec
#   scenario       the Scenario model: checks across sections, the objects it builds

from __future__ import annotations

from coopgvf.scenario.agents import AGENT_MODEL_KEYS as AGENT_MODEL_KEYS
from coopgvf.scenario.agents import MAX_AGENTS, AgentSpec, EdgeSpec, RingSpec
from coopgvf.scenario.base import key_path
from coopgvf.scenario.communication import CommunicationSpec
from coopgvf.scenario.communication import DropoutSpec as DropoutSpec
from coopgvf.scenario.communication import TopologySpec as TopologySpec
from coopgvf.scenario.field import FieldSpec
from coopgvf.scenario.paths import CirclePath as CirclePath
from coopgvf.scenario.paths import EllipsePath as EllipsePath
from coopgvf.scenario.paths import ExpressionPathSpec as ExpressionPathSpec
from coopgvf.scenario.paths import HelixPath as HelixPath
from coopgvf.scenario.paths import LemniscatePath as LemniscatePath
from coopgvf.scenario.paths import LinePath as LinePath
from coopgvf.scenario.paths import LissajousPath as LissajousPath
from coopgvf.scenario.paths import PathSpec
from coopgvf.scenario.paths import SplinePathSpec as SplinePathSpec
from coopgvf.scenario.paths import TrefoilPath as TrefoilPath
from coopgvf.scenario.scenario import Scenario
from coopgvf.scenario.solver import MAX_OUTPUT_SAMPLES, METHODS, SolverSpec
from coopgvf.scenario.targets import AircraftTarget as AircraftTarget
from coopgvf.scenario.targets import PrescribedTarget as PrescribedTarget
from coopgvf.scenario.targets import StaticTarget as StaticTarget
from coopgvf.scenario.targets import TargetSpec
from coopgvf.scenario.targets import UnicycleTarget as UnicycleTarget
from coopgvf.scenario.transforms import ExpressionTransformSpec as ExpressionTransformSpec
from coopgvf.scenario.transforms import RigidTransform as RigidTransform
from coopgvf.scenario.transforms import TransformSpec
from coopgvf.scenario.values import FormulaText as FormulaText
from coopgvf.scenario.values import NonNegativeNumber as NonNegativeNumber
from coopgvf.scenario.values import Number as Number
from coopgvf.scenario.values import PositiveNumber as PositiveNumber
from coopgvf.scenario.values import PositiveScalars as PositiveScalars
from coopgvf.scenario.values import Scalars as Scalars
from coopgvf.scenario.values import StrictInt as StrictInt
from coopgvf.scenario.values import ThetaFormula as ThetaFormula
from coopgvf.scenario.values import TimeValue as TimeValue
from coopgvf.scenario.values import Vector as Vector

__all__ = [
    "MAX_AGENTS",
    "MAX_OUTPUT_SAMPLES",
    "METHODS",
    "AgentSpec",
    "CommunicationSpec",
    "EdgeSpec",
    "FieldSpec",
    "PathSpec",
    "RingSpec",
    "Scenario",
    "SolverSpec",
    "TargetSpec",
    "TransformSpec",
    "key_path",
]
