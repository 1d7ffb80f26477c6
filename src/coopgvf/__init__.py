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
    "AbstractPath": "coopgvf.model.paths",
    "TrigPath": "coopgvf.model.paths",
    "Line": "coopgvf.model.paths",
    "Circle": "coopgvf.model.paths",
    "Ellipse": "coopgvf.model.paths",
    "Lissajous": "coopgvf.model.paths",
    "Trefoil": "coopgvf.model.paths",
    "Lemniscate": "coopgvf.model.paths",
    "FigureEight": "coopgvf.model.paths",
    "Helix": "coopgvf.model.paths",
    "ExpressionPath": "coopgvf.model.paths",
    "SplinePath": "coopgvf.model.paths",
    # formulas
    "Formula": "coopgvf.model.formula",
    # transformations and targets
    "AbstractTransform": "coopgvf.model.transforms",
    "Rigid2D": "coopgvf.model.transforms",
    "Rigid3D": "coopgvf.model.transforms",
    "CallableTransform": "coopgvf.model.transforms",
    "ExpressionTransform": "coopgvf.model.transforms",
    "AbstractKinematics": "coopgvf.model.targets",
    "Static": "coopgvf.model.targets",
    "Unicycle": "coopgvf.model.targets",
    "Aircraft": "coopgvf.model.targets",
    "Prescribed": "coopgvf.model.targets",
    # field, coordination, metrics
    "GuidingField": "coopgvf.model.field",
    "inertial_command": "coopgvf.model.field",
    "Formation": "coopgvf.model.formation",
    "path_error": "coopgvf.model.metrics",
    "field_norm": "coopgvf.model.metrics",
    "lyapunov": "coopgvf.model.metrics",
    "coordination_error": "coopgvf.model.metrics",
    # simulation
    "CooperativeSystem": "coopgvf.engine.system",
    "RK4": "coopgvf.engine.solvers",
    "Adaptive": "coopgvf.engine.solvers",
    "simulate": "coopgvf.engine.simulate",
    "simulate_batch": "coopgvf.engine.simulate",
    "SimulationResult": "coopgvf.engine.result",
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
