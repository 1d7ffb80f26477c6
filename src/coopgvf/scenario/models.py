"""Pydantic models of a scenario file, and how each section builds the library's objects.

Every model forbids unknown keys; the variants of ``[path]``, ``[target]`` and ``[transform]``
are discriminated unions on ``kind``. Validation happens in three layers:

1. field by field: numbers may be numbers or constant formula strings (``"pi/4"``, evaluated
   with :func:`coopgvf.formula.constant`, never ``eval``); functions of time stay as given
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

# The models live in sub-modules, one section each; every name this module defined before
# the split is re-exported here, so ``coopgvf.scenario.models`` stays an import path (the
# loader, docs/gen_pages.py and the tests use it):
#   base           key_path and _show (messages), _section, _check_length, _Model, _Variant
#   values         the annotated number and formula types (Number, TimeValue, ...), validators
#   paths          [path]: LinePath, CirclePath, ..., SplinePathSpec and PathSpec
#   targets        [target]: StaticTarget, UnicycleTarget, AircraftTarget, PrescribedTarget
#   transforms     [transform]: RigidTransform, ExpressionTransformSpec and TransformSpec
#   field          [field]: FieldSpec
#   agents         [[agents]], [[edges]], [ring]: AgentSpec, EdgeSpec, RingSpec, MAX_AGENTS
#   solver         [solver]: SolverSpec, METHODS, MAX_OUTPUT_SAMPLES
#   communication  [communication]: CommunicationSpec, DropoutSpec, TopologySpec
#   scenario       the Scenario model: checks across sections, build_system, run

from __future__ import annotations

from coopgvf.scenario.agents import _VEHICLE_KEYS as _VEHICLE_KEYS
from coopgvf.scenario.agents import AGENT_MODEL_KEYS as AGENT_MODEL_KEYS
from coopgvf.scenario.agents import MAX_AGENTS, AgentSpec, EdgeSpec, RingSpec
from coopgvf.scenario.agents import _ring_positions as _ring_positions
from coopgvf.scenario.base import _check_length as _check_length
from coopgvf.scenario.base import _Model as _Model
from coopgvf.scenario.base import _section as _section
from coopgvf.scenario.base import _show as _show
from coopgvf.scenario.base import _Variant as _Variant
from coopgvf.scenario.base import key_path
from coopgvf.scenario.communication import CommunicationSpec
from coopgvf.scenario.communication import DropoutSpec as DropoutSpec
from coopgvf.scenario.communication import TopologySpec as TopologySpec
from coopgvf.scenario.communication import _probability as _probability
from coopgvf.scenario.communication import _rate as _rate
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
from coopgvf.scenario.solver import _method as _method
from coopgvf.scenario.targets import AircraftTarget as AircraftTarget
from coopgvf.scenario.targets import PrescribedTarget as PrescribedTarget
from coopgvf.scenario.targets import StaticTarget as StaticTarget
from coopgvf.scenario.targets import TargetSpec
from coopgvf.scenario.targets import UnicycleTarget as UnicycleTarget
from coopgvf.scenario.transforms import ExpressionTransformSpec as ExpressionTransformSpec
from coopgvf.scenario.transforms import RigidTransform as RigidTransform
from coopgvf.scenario.transforms import TransformSpec
from coopgvf.scenario.transforms import _transform_kind as _transform_kind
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
from coopgvf.scenario.values import _formula_in as _formula_in
from coopgvf.scenario.values import _formula_text as _formula_text
from coopgvf.scenario.values import _is_number as _is_number
from coopgvf.scenario.values import _non_negative as _non_negative
from coopgvf.scenario.values import _not_bool as _not_bool
from coopgvf.scenario.values import _number as _number
from coopgvf.scenario.values import _number_or_list as _number_or_list
from coopgvf.scenario.values import _pair as _pair
from coopgvf.scenario.values import _positive as _positive
from coopgvf.scenario.values import _type_name as _type_name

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
