"""coopgvf: non-singular cooperative guiding vector fields for paths on moving targets.

The public API is re-exported here lazily (importing :mod:`coopgvf` costs nothing until a
name is used), so that the command line starts quickly.

Examples
--------
>>> import numpy as np
>>> import coopgvf as cg
>>> field = cg.GuidingField(cg.Ellipse(2.0, 1.0), k=[1.0, 1.0], g=1.0)
>>> float(np.round(field.norm([2.0, 0.0], 0.0), 6))
1.414214
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    # paths
    "AbstractPath": "coopgvf.paths",
    "TrigPath": "coopgvf.paths",
    "Line": "coopgvf.paths",
    "Circle": "coopgvf.paths",
    "Ellipse": "coopgvf.paths",
    "Lissajous": "coopgvf.paths",
    "Trefoil": "coopgvf.paths",
    "Lemniscate": "coopgvf.paths",
    "FigureEight": "coopgvf.paths",
    "Helix": "coopgvf.paths",
    "ExpressionPath": "coopgvf.paths",
    "SplinePath": "coopgvf.paths",
    # formulas
    "Formula": "coopgvf.formula",
    # transformations and targets
    "AbstractTransform": "coopgvf.transforms",
    "Rigid2D": "coopgvf.transforms",
    "Rigid3D": "coopgvf.transforms",
    "CallableTransform": "coopgvf.transforms",
    "ExpressionTransform": "coopgvf.transforms",
    "AbstractKinematics": "coopgvf.kinematics",
    "Static": "coopgvf.kinematics",
    "Unicycle": "coopgvf.kinematics",
    "Aircraft": "coopgvf.kinematics",
    "Prescribed": "coopgvf.kinematics",
    # field, coordination, metrics
    "GuidingField": "coopgvf.field",
    "inertial_command": "coopgvf.field",
    "Formation": "coopgvf.coordination",
    "path_error": "coopgvf.metrics",
    "field_norm": "coopgvf.metrics",
    "lyapunov": "coopgvf.metrics",
    "coordination_error": "coopgvf.metrics",
    # simulation
    "CooperativeSystem": "coopgvf.system",
    "RK4": "coopgvf.solvers",
    "Adaptive": "coopgvf.solvers",
    "simulate": "coopgvf.simulation",
    "simulate_batch": "coopgvf.simulation",
    "SimulationResult": "coopgvf.result",
    # errors
    "CoopGVFError": "coopgvf.errors",
    "FormulaError": "coopgvf.errors",
    "PathError": "coopgvf.errors",
    "TransformError": "coopgvf.errors",
    "SingularJacobianError": "coopgvf.errors",
    "AttitudeSingularityError": "coopgvf.errors",
    "GraphError": "coopgvf.errors",
    "ScenarioError": "coopgvf.errors",
    "SimulationError": "coopgvf.errors",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'coopgvf' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
