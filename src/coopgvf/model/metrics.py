"""Scalar measures of a state: path error, field norm, Lyapunov value, coordination error."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.model.field import GuidingField
from coopgvf.model.formation import Formation
from coopgvf.model.paths.base import AbstractPath

__all__ = ["coordination_error", "field_norm", "lyapunov", "path_error"]


def path_error(path: AbstractPath, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """``|P X - f(theta)|`` (Euclidean), shape ``(...)``.

    Examples
    --------
    >>> from coopgvf.model.paths import Circle
    >>> float(path_error(Circle(1.0), [2.0, 0.0], 0.0))
    1.0
    """
    return np.linalg.norm(np.asarray(x_p, dtype=float) - path.evaluate(theta), axis=-1)


def field_norm(field: GuidingField, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """``|chi_P|`` over all ``n + 1`` components (no coordination term), shape ``(...)``."""
    return field.norm(x_p, theta)


def lyapunov(field: GuidingField, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """``V = 1/2 sum k_i phi_i^2``, shape ``(...)``."""
    return field.lyapunov(x_p, theta)


def coordination_error(formation: Formation, theta: ArrayLike) -> NDArray[np.float64]:
    """``theta_i - theta_j - Delta_ij`` per edge, shape ``(..., E)``."""
    return formation.edge_errors(theta)
