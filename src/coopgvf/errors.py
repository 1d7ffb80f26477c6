"""Exception types of coopgvf.

Every error the library raises on purpose derives from :class:`CoopGVFError`, which is a
:class:`ValueError`, so that callers can catch the project's own errors in one place and the
command line can turn them into one clear line.
"""

from __future__ import annotations

__all__ = [
    "AttitudeSingularityError",
    "CoopGVFError",
    "FormulaError",
    "GraphError",
    "PathError",
    "ScenarioError",
    "SimulationError",
    "SingularJacobianError",
    "TransformError",
]


class CoopGVFError(ValueError):
    """Base class of every error raised on purpose by coopgvf."""


class FormulaError(CoopGVFError):
    """A formula given as text was refused (syntax, unknown name, unsafe construct)."""


class PathError(CoopGVFError):
    """A path was given invalid parameters."""


class TransformError(CoopGVFError):
    """A transformation or target kinematics was given invalid parameters."""


class SingularJacobianError(TransformError):
    """The Jacobian of a transformation is singular or too badly conditioned to invert."""


class AttitudeSingularityError(TransformError):
    """Z-Y-X Euler angles reached pitch = +-pi/2, where the Euler-rate equations are singular."""


class GraphError(CoopGVFError):
    """A communication graph or its offsets were refused."""


class ScenarioError(CoopGVFError):
    """A scenario file or value was refused."""


class SimulationError(CoopGVFError):
    """A simulation could not proceed (solver failure, non-finite state)."""
