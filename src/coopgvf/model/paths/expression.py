"""A path given by formulas in text, with exact derivatives from sympy."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import PathError
from coopgvf.model.formula import Formula
from coopgvf.model.paths.base import AbstractPath, check_order

__all__ = ["ExpressionPath"]


class ExpressionPath(AbstractPath):
    """Path ``f(theta)`` whose components are formulas in ``theta``.

    The text is parsed with a whitelist of functions and symbols (see :mod:`coopgvf.model.formula`),
    never evaluated as Python; the derivatives are exact (sympy), compiled to numpy once.

    Parameters
    ----------
    *components : str
        One formula per dimension, e.g. ``"2*cos(theta)", "sin(theta)"``.
    variable : str
        Name of the parameter in the formulas (default ``"theta"``).
    period : float, optional
        Period of a closed path, if known (used for ring offsets and plots).

    Examples
    --------
    >>> p = ExpressionPath("2*cos(theta)", "sin(theta)")
    >>> np.round(p.derivative(0.0), 12) + 0.0
    array([0., 1.])
    """

    def __init__(self, *components: str, variable: str = "theta", period: float | None = None):
        if len(components) < 1:
            raise PathError("an expression path needs at least one component formula")
        self.variable = variable
        self.components = tuple(Formula(c, (variable,)) for c in components)
        self.dim = len(self.components)
        if all(f.is_constant for f in self.components):
            raise PathError(
                f"every component is a constant, so the path is a single point; at least one "
                f"must depend on {variable} (like a spline's or a line's points, a path must move)"
            )
        if period is not None:
            period = float(period)
            if not np.isfinite(period) or period <= 0:
                raise PathError(f"period must be a finite number > 0, got {period!r}")
        self.period = period
        self._derivatives: dict[int, tuple[Formula, ...]] = {0: self.components}

    def _formulas(self, order: int) -> tuple[Formula, ...]:
        if order not in self._derivatives:
            self._derivatives[order] = tuple(
                f.derivative(self.variable, order) for f in self.components
            )
        return self._derivatives[order]

    def evaluate(self, theta: ArrayLike) -> NDArray[np.float64]:
        return self.derivative(theta, 0)

    def derivative(self, theta: ArrayLike, order: int = 1) -> NDArray[np.float64]:
        order = check_order(order)
        theta = np.asarray(theta, dtype=float)
        parts = [np.broadcast_to(f(theta), theta.shape) for f in self._formulas(order)]
        return np.stack(parts, axis=-1).astype(float)

    def __repr__(self) -> str:
        inner = ", ".join(repr(f.text) for f in self.components)
        return f"ExpressionPath({inner}, variable={self.variable!r})"
