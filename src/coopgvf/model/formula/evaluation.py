"""Numbers from formulas: the sympy-free numeric form, lambdify's input and exact constants.

A :class:`~coopgvf.model.formula.Formula` gets its values in one of two ways. Simple formulas take
the numeric form of :mod:`coopgvf.model.formula.numeric` (:func:`numeric_form_of`,
:func:`number_form`),
which never imports sympy. The others are evaluated by :func:`sympy.lambdify` from the sympy
expression (prepared by :func:`numeric_form`), or exactly by sympy for constants
(:func:`real_value`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from coopgvf.errors import FormulaError
from coopgvf.model.formula.build import checked_tree
from coopgvf.model.formula.lazy import sympy
from coopgvf.model.formula.messages import quote, short
from coopgvf.model.formula.numeric import NumericFormula, compile_numeric
from coopgvf.model.formula.sizes import undefined_values

_IMAG_NOISE = 1e-15  # relative imaginary parts this small are rounding noise of evalf


def real_value(expr: sympy.Expr, text: str) -> float:
    """Evaluate a constant expression to a finite real float."""
    if expr.has(*undefined_values()):
        raise FormulaError(f"formula {quote(text)} is undefined (it evaluates to {short(expr)})")
    try:
        re_part, im_part = expr.evalf(20).as_real_imag()
    except Exception as exc:
        raise FormulaError(
            f"cannot evaluate formula {quote(text)}: {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(re_part, sympy.Number) or not isinstance(im_part, sympy.Number):
        raise FormulaError(f"cannot evaluate formula {quote(text)} to a number")
    if im_part != 0 and not abs(im_part) <= _IMAG_NOISE * abs(re_part):
        raise FormulaError(
            f"formula {quote(text)} is not a real number (it evaluates to {short(expr)})"
        )
    try:
        value = float(re_part)
    except (OverflowError, TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        raise FormulaError(f"formula {quote(text)} does not evaluate to a finite number")
    return value


STEP_NAME = "_coopgvf_heaviside"


def heaviside(u: Any, at_zero: Any = 0.5) -> Any:
    """Numpy Heaviside step (the value at 0 defaults to 1/2, as in sympy)."""
    return np.heaviside(u, at_zero)


def numeric_form(expr: sympy.Expr) -> sympy.Expr:
    """Prepare an expression for :func:`sympy.lambdify` with numpy.

    Exact numbers beyond 2**53 become floats (numpy cannot take huge Python integers; they
    may become inf), and Heaviside steps (from derivatives of min, max) are evaluated with
    :func:`numpy.heaviside`: sympy would print them as a Piecewise whose conditions do not
    broadcast arrays of different shapes.
    """
    limit = 2**53
    big = {
        n: sympy.Float(n, 17)
        for n in expr.atoms(sympy.Rational)
        if abs(int(n.p)) > limit or int(n.q) > limit
    }
    if big:
        expr = expr.xreplace(big)
    if expr.has(sympy.Heaviside):
        step = sympy.Function(STEP_NAME)
        expr = expr.replace(sympy.Heaviside, lambda *args: step(*args))
    return expr


def numeric_form_of(text: str, names: tuple[str, ...]) -> NumericFormula | None:
    """The sympy-free numeric form of ``text`` when it has one (None: sympy decides).

    Checks the text exactly as :func:`parse` does first, so errors are the same.
    """
    return compile_numeric(checked_tree(text, names), names)


def number_form(number: float) -> NumericFormula:
    return NumericFormula(lambda *values: number, (), number, lambda *values: number)
