"""Cheap size estimates of sympy numbers, made before sympy computes anything expensive.

:class:`coopgvf.model.formula.build._Builder` refuses, with these, numbers too large to compute
with (``10**10**10``) and undefined values (``1/0``) as each part of an expression is built.
"""

from __future__ import annotations

import math

from coopgvf.model.formula.lazy import mpmath, sympy
from coopgvf.model.formula.limits import MAX_NUMBER_LOG10

_LOG10_2 = math.log10(2.0)


def undefined_values() -> tuple:
    """sympy's undefined values (complex infinity, nan, +-oo)."""
    return (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


def log10_abs(value: sympy.Expr) -> float | None:
    """``log10(|value|)`` of a numeric expression, cheaply; ``-inf`` for 0, None if unknown."""
    if isinstance(value, sympy.Integer):
        p = int(value)
        return -math.inf if p == 0 else math.log10(abs(p))
    if isinstance(value, sympy.Rational):
        return math.log10(abs(int(value.p))) - math.log10(int(value.q))
    if isinstance(value, sympy.Float):
        m = mpmath.mpf(value._mpf_)
        if m == 0:
            return -math.inf
        if not mpmath.isfinite(m):
            return None
        return float(mpmath.log10(abs(m)))
    if value in undefined_values():
        return None
    try:
        approx = value.evalf(15)
        re_part, im_part = approx.as_real_imag()
    except Exception:
        return None
    parts = []
    for part in (re_part, im_part):
        if not isinstance(part, sympy.Number):
            return None
        if isinstance(part, sympy.Float | sympy.Rational):
            parts.append(log10_abs(part))
        else:  # oo, nan, ...
            return None
    if any(p is None for p in parts):
        return None
    return max(parts)  # type: ignore[type-var]


def number_too_big(node: sympy.Basic) -> bool:
    """True when a sympy number has more than ~400 decimal digits (either way for ratios)."""
    limit_bits = MAX_NUMBER_LOG10 / _LOG10_2
    if isinstance(node, sympy.Rational):
        return int(node.p).bit_length() > limit_bits or int(node.q).bit_length() > limit_bits
    if isinstance(node, sympy.Float):
        mpf = node._mpf_
        if len(mpf) == 4 and mpf[1]:
            return mpf[2] + mpf[3] > limit_bits
    return False
