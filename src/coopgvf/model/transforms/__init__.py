"""Transformations ``P X = F(I X, zeta, t)`` from the inertial frame to the moving frame.

The field is designed in ``{P}``; a robot moves in ``{I}``. Differentiating
``P X = F(I X, zeta(t), t)`` gives ``P Xdot = J I Xdot + dF/dzeta zetadot + dF/dt`` with
``J = dF/d(I X)``, so asking ``P Xdot = chi_x`` gives the inertial command
(docs/theory.md section 4)::

    I Xdot = J^-1 (chi_x - feedforward),   feedforward = dF/dzeta zetadot + dF/dt

Every transformation here implements :class:`AbstractTransform`; arrays of points have shape
``(..., n)`` and ``zeta`` is the target's state vector (one target, shape ``(m,)``).
"""

from coopgvf.model.transforms.base import DEFAULT_MAX_CONDITION, AbstractTransform, check_invertible
from coopgvf.model.transforms.callable_map import CallableTransform
from coopgvf.model.transforms.expression import ExpressionTransform
from coopgvf.model.transforms.rigid import Rigid2D, Rigid3D

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "AbstractTransform",
    "CallableTransform",
    "ExpressionTransform",
    "Rigid2D",
    "Rigid3D",
    "check_invertible",
]
