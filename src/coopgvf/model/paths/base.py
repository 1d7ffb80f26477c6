"""The contract every path implements.

A path is a map ``f: R -> R^n`` from the real parameter ``theta`` to a point of the moving frame
``{P}`` (docs/theory.md section 2). ``theta`` lives on the real line, not on a circle: a closed
path is unrolled, which is what removes the singular points of the guiding vector field.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import PathError

__all__ = ["AbstractPath", "finite_difference_derivative"]


class AbstractPath(ABC):
    """A twice-differentiable path ``f(theta)`` in ``n`` dimensions.

    Contract a subclass fulfils:

    1. ``dim`` is the dimension ``n`` of the space the path lives in (2 or 3 in practice; the
       maths is n-D).
    2. ``evaluate(theta)`` accepts a scalar or an array of any shape and returns an array of
       shape ``np.shape(theta) + (dim,)``.
    3. ``derivative(theta, order)`` returns the ``order``-th derivative ``d^k f / d theta^k``
       with the same shape as ``evaluate``. The base class provides a central
       finite-difference fallback; closed forms override it and tests compare the two.
    4. ``period`` is the smallest ``T > 0`` with ``f(theta + T) = f(theta)`` when the path is
       closed and the period is known, else ``None``.

    Assumption 1 of the paper (bounded ``f'`` and ``f''``) is the subclass's responsibility.
    """

    dim: int
    period: float | None = None
    #: Unit of ``theta`` in labels and files: ``"rad"`` for angle-like parameters (the closed
    #: forms, formulas by default), ``"m"`` for arc length (splines).
    theta_unit: str = "rad"

    @abstractmethod
    def evaluate(self, theta: ArrayLike) -> NDArray[np.float64]:
        """Point ``f(theta)``, shape ``np.shape(theta) + (dim,)``."""

    def derivative(self, theta: ArrayLike, order: int = 1) -> NDArray[np.float64]:
        """Derivative of order ``order`` (>= 0) of ``f`` at ``theta``.

        The generic implementation uses central finite differences of :meth:`evaluate`; it is
        accurate to about 1e-7 for order 1 and 1e-5 for order 2 on well-scaled paths.
        """
        order = check_order(order)
        if order == 0:
            return self.evaluate(theta)
        return finite_difference_derivative(self.evaluate, theta, order)

    def evaluate_with_derivatives(
        self, theta: ArrayLike, order: int = 1
    ) -> tuple[NDArray[np.float64], ...]:
        """``(f, f', ..., f^(order))`` at ``theta`` in one call (subclasses may share work)."""
        return tuple(self.derivative(theta, k) for k in range(check_order(order) + 1))

    def __call__(self, theta: ArrayLike) -> NDArray[np.float64]:
        return self.evaluate(theta)

    @property
    def is_closed(self) -> bool:
        """Whether the path is known to be closed (has a finite period)."""
        return self.period is not None


def check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise PathError(f"derivative order must be an integer >= 0, got {order!r}")
    return int(order)


def finite_difference_derivative(func, theta: ArrayLike, order: int, h: float | None = None):
    """Central finite-difference derivative of order 1 or 2 (higher orders by recursion).

    Parameters
    ----------
    func : callable
        Maps an array of ``theta`` to an array of shape ``theta.shape + (n,)``.
    theta : array_like
        Where to differentiate.
    order : int
        Derivative order, >= 1.
    h : float, optional
        Step; defaults to a step scaled for the order (``1e-5`` for order 1, ``1e-4`` else).

    Examples
    --------
    >>> import numpy as np
    >>> d = finite_difference_derivative(lambda t: np.stack([np.sin(t)], -1), 0.0, 1)
    >>> bool(abs(d[0] - 1.0) < 1e-8)
    True
    """
    theta = np.asarray(theta, dtype=float)
    if order == 1:
        h = 1e-5 if h is None else h
        return (func(theta + h) - func(theta - h)) / (2 * h)
    if order == 2:
        h = 1e-4 if h is None else h
        return (func(theta + h) - 2 * func(theta) + func(theta - h)) / h**2
    # central n-th difference: h^-n sum_k (-1)^k C(n, k) f(x + (n/2 - k) h), error O(h^2),
    # with the step balancing truncation against round-off (eps / h^n)
    h = np.finfo(float).eps ** (1.0 / (order + 2)) * 2 if h is None else h
    total = 0.0
    for k in range(order + 1):
        total = total + (-1) ** k * comb(order, k) * func(theta + (order / 2 - k) * h)
    return total / h**order
