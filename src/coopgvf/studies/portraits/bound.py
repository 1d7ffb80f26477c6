"""The lower bound of the non-singular field's norm at a fixed ``theta``, and where it is hit."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.model.field import GuidingField
from coopgvf.model.paths import Circle  # noqa: F401  (the doctests use it)
from coopgvf.studies.portraits.checks import check_finite

__all__ = ["min_norm_bound", "min_norm_point"]


def min_norm_bound(field: GuidingField, theta: ArrayLike) -> NDArray[np.float64]:
    """The infimum over all positions ``P X`` of ``|chi_P(P X, theta)|`` (all n+1 components).

    docs/theory.md section 3: with ``d = f'(theta)`` and ``u = K phi`` (which ranges over all of
    ``R^n`` as ``P X`` does), ``chi_P = s (d, 1) + A u`` with ``A = [[-G_x], [g d^T]]``. The
    vector ``m = (g G_x^-1 d, 1)`` is orthogonal to the range of ``A`` (that is why
    ``chi_x = 0`` forces ``chi_theta = s (1 + g sum d_i^2 / g_xi) != 0``), so the distance
    of ``chi_P`` from zero is at least the component along ``m``::

        inf |chi_P| = (1 + g sum_i d_i^2 / g_xi) / sqrt(1 + g^2 sum_i d_i^2 / g_xi^2)  > 0

    attained where ``chi_P`` is parallel to ``m`` (:func:`min_norm_point`); for
    ``g = g_x = 1`` it is ``sqrt(1 + |f'|^2)``, reached on the path itself. It does not
    depend on ``K``, nor on the travel direction ``s``.

    Parameters
    ----------
    field : GuidingField
        The non-singular field.
    theta : array_like
        Values of ``theta``.

    Returns
    -------
    ndarray, shape ``np.shape(theta)``

    Examples
    --------
    >>> from coopgvf.model.paths import Ellipse
    >>> fld = GuidingField(Ellipse(2.0, 1.0), k=3.0, g=0.5)
    >>> b = min_norm_bound(fld, np.linspace(0, 2 * np.pi, 5))
    >>> bool(np.all(b > 0)), b.shape
    (True, (5,))
    """
    d = field.path.derivative(np.asarray(theta, dtype=float), 1)
    num = 1.0 + field.g * np.sum(d**2 / field.g_x, axis=-1)
    den = np.sqrt(1.0 + field.g**2 * np.sum(d**2 / field.g_x**2, axis=-1))
    return num / den


def min_norm_point(field: GuidingField, theta: float) -> NDArray[np.float64]:
    """The position ``P X`` where ``|chi_P(., theta)|`` attains :func:`min_norm_bound`.

    There ``chi_P = c m`` with ``m = (g G_x^-1 d, 1)``, ``d = f'(theta)`` and
    ``c = s (1 + g sum d_i^2/g_xi) / (1 + g^2 sum d_i^2/g_xi^2)``; solving
    ``chi_x = s d - G_x K phi = c g G_x^-1 d`` gives
    ``phi = K^-1 G_x^-1 (s - c g G_x^-1) d``.

    Examples
    --------
    >>> fld = GuidingField(Circle(1.0))       # g = g_x = 1: the minimum is on the path
    >>> np.round(min_norm_point(fld, 0.0), 12) + 0.0
    array([1., 0.])
    """
    theta = check_finite(theta, "theta")
    f, d = field.path.evaluate_with_derivatives(theta, 1)
    s, g, gx = field.sign, field.g, field.g_x
    c = s * (1.0 + g * np.sum(d**2 / gx)) / (1.0 + g**2 * np.sum(d**2 / gx**2))
    return f + (s - c * g / gx) * d / (gx * field.k)
