"""The :class:`Formula` class (exact derivatives, numpy evaluation) and :func:`constant`."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from coopgvf.errors import FormulaError
from coopgvf.model.formula.build import build_expr, checked_tree, parse
from coopgvf.model.formula.evaluation import (
    STEP_NAME,
    heaviside,
    number_form,
    numeric_form,
    numeric_form_of,
    real_value,
)
from coopgvf.model.formula.lazy import sympy
from coopgvf.model.formula.messages import quote
from coopgvf.model.formula.names import check_variables, real_symbols
from coopgvf.model.formula.numeric import NumericFormula, compile_numeric

__all__ = ["Formula", "constant"]


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _as_float(number: object) -> float:
    """``float(number)``, or nan where Python cannot make one (an integer beyond a float's
    range, say): the callers refuse non-finite values with their own message."""
    try:
        return float(number)  # type: ignore[arg-type]
    except (OverflowError, ValueError, TypeError):
        return math.nan


class Formula:
    """A parsed formula ``f(variables)`` with exact derivatives and a fast numpy evaluator.

    Parameters
    ----------
    text : str or float or int
        The formula text (see :func:`parse` for the grammar), or a number.
    variables : sequence of str, optional
        Names of the variables, in the order :meth:`__call__` takes them.

    Attributes
    ----------
    text : str
        The original text; for a number, the ``repr`` of it as a float.
    expr : sympy.Expr
        The parsed expression.
    variables : tuple of str
        The variable names.
    symbols : tuple of sympy.Symbol
        The real symbols of the variables.
    is_constant : bool
        True when the expression depends on none of the variables.

    Examples
    --------
    >>> f = Formula("2*cos(theta)", ["theta"])
    >>> f(0.0)
    2.0
    >>> f(np.array([0.0, np.pi]))
    array([ 2., -2.])
    >>> f.derivative("theta")
    Formula('-2*sin(theta)', variables=('theta',))
    >>> Formula("pi/4").value()
    0.7853981633974483
    >>> Formula("1", ["t"])(np.zeros(3))
    array([1., 1., 1.])
    """

    text: str
    variables: tuple[str, ...]

    def __init__(self, text: str | float | int, variables: Sequence[str] = ()) -> None:
        names = check_variables(variables)
        if isinstance(text, str):
            tree = checked_tree(text, names)  # read and checked once for both forms
            numeric = compile_numeric(tree, names)
            if numeric is not None:  # values need no sympy; the expression is built on demand
                self._setup(text, None, names)
                self._numeric = numeric
                return
            expr = build_expr(tree, text, names)
        elif _is_number(text):
            number = _as_float(text)
            if not math.isfinite(number):
                raise FormulaError(f"formula {quote(repr(text))} is not a finite number")
            self._setup(repr(number), None, names)
            self._number = True
            self._numeric = number_form(number)
            return
        else:
            raise FormulaError(f"a formula must be a string or a number, got {type(text).__name__}")
        self._setup(text, expr, names)

    def _setup(self, text: str, expr: sympy.Expr | None, names: tuple[str, ...]) -> None:
        self.text = text
        self._expr = expr
        self.variables = names
        self._syms: tuple[sympy.Symbol, ...] | None = None
        self._numeric: NumericFormula | None = None
        self._number = False  # made from a number rather than text
        self._func: Callable[..., Any] | None = None

    @property
    def expr(self) -> sympy.Expr:
        """The parsed sympy expression (built on first use for simple formulas)."""
        if self._expr is None:
            if self._number:
                self._expr = sympy.Float(float(self.text))
            else:
                self._expr = parse(self.text, self.variables)
        return self._expr

    @property
    def symbols(self) -> tuple[sympy.Symbol, ...]:
        """The real sympy symbols of the variables."""
        if self._syms is None:
            self._syms = real_symbols(self.variables)
        return self._syms

    @classmethod
    def from_expr(cls, expr: sympy.Expr, variables: Sequence[str]) -> Formula:
        """Wrap a sympy expression built by code (not text) as a formula.

        Symbols are matched to ``variables`` by name (and replaced by the real symbols);
        any other free symbol is refused.

        Examples
        --------
        >>> t = sympy.Symbol("t")
        >>> Formula.from_expr(t**2 + 1, ["t"])(3.0)
        10.0
        """
        names = check_variables(variables)
        if isinstance(expr, int | float) and not isinstance(expr, bool):
            expr = sympy.Integer(expr) if isinstance(expr, int) else sympy.Float(expr)
        if not isinstance(expr, sympy.Expr):
            raise FormulaError(f"expected a sympy expression, got {type(expr).__name__}")
        real = dict(zip(names, real_symbols(names), strict=True))
        replace = {}
        for sym in expr.free_symbols:
            name = getattr(sym, "name", None)
            if name not in real:
                raise FormulaError(
                    f"expression {expr} depends on {sym}, which is not among the "
                    f"variables ({', '.join(names) or 'none'})"
                )
            replace[sym] = real[name]
        expr = expr.xreplace(replace)
        formula = cls.__new__(cls)
        formula._setup(str(expr), expr, names)
        return formula

    @property
    def is_constant(self) -> bool:
        """True when the expression has no free symbols."""
        if self._numeric is not None:
            return self._numeric.is_constant
        return not self.expr.free_symbols

    def value(self) -> float:
        """The value of a constant formula, as a finite real float.

        Raises
        ------
        FormulaError
            If the formula depends on a variable, or is not a finite real number.

        Examples
        --------
        >>> Formula("2*pi").value()
        6.283185307179586

        Simple formulas are evaluated in floating point (:mod:`coopgvf.model.formula.numeric`),
        others exactly by sympy and then rounded, so results may differ in the last digit:

        >>> Formula("sqrt(2)**2").value(), Formula("floor(sqrt(2)**2)").value()
        (2.0000000000000004, 2.0)
        """
        if not self.is_constant:
            if self._numeric is not None:
                used = list(self._numeric.used)
            else:
                used = [
                    n
                    for n, s in zip(self.variables, self.symbols, strict=True)
                    if s in self.expr.free_symbols
                ]
            raise FormulaError(
                f"formula {quote(self.text)} is not a constant: it depends on {', '.join(used)}"
            )
        if self._numeric is not None:
            return float(self._numeric.value)  # type: ignore[arg-type]
        return real_value(self.expr, self.text)

    def _compiled(self) -> Callable[..., Any]:
        if self._func is None and self._numeric is not None:
            self._func = self._numeric.evaluate
        if self._func is None:
            try:
                self._func = sympy.lambdify(
                    self.symbols,
                    numeric_form(self.expr),
                    modules=[{STEP_NAME: heaviside}, "numpy"],
                    dummify=True,
                )
            except Exception as exc:
                raise FormulaError(
                    f"formula {quote(self.text)} cannot be evaluated numerically: {exc}"
                ) from None
        return self._func

    def __call__(self, *args: Any) -> np.ndarray | float:
        """Evaluate at scalars or arrays (broadcast together), one per variable.

        The result has the broadcast shape of the arguments, even where the formula does not
        depend on some of them; all-scalar arguments give a Python float.

        Examples
        --------
        >>> Formula("x*y", ["x", "y"])(np.array([1.0, 2.0]), np.array([[1.0], [10.0]]))
        array([[ 1.,  2.],
               [10., 20.]])
        """
        if len(args) != len(self.variables):
            raise TypeError(
                f"formula {quote(self.text)} takes {len(self.variables)} argument(s) "
                f"({', '.join(self.variables)}), got {len(args)}"
            )
        if self._numeric is not None and all(type(a) is float for a in args):
            return self._numeric.scalar(*args)  # scalar in, scalar out (no complex values here)
        function = self._compiled()
        arrays = [np.asarray(arg, dtype=float) for arg in args]
        shape = np.broadcast_shapes(*(a.shape for a in arrays)) if arrays else ()
        try:
            out = np.asarray(function(*arrays))
        except (TypeError, ValueError) as exc:  # e.g. atan2 of a complex constant
            raise FormulaError(
                f"cannot evaluate formula {quote(self.text)}: {type(exc).__name__}: {exc}"
            ) from None
        if np.iscomplexobj(out):
            if np.any(out.imag != 0):
                raise FormulaError(f"formula {quote(self.text)} gave a complex value")
            out = out.real
        if out.shape != shape or out.dtype != np.float64:
            out = np.array(np.broadcast_to(out, shape), dtype=float)
        if shape == ():
            return float(out)
        return out

    def scalar(self) -> Callable[..., float]:
        """The fastest evaluator of one point: floats in (one per variable), a float out.

        For the formulas with a numeric form this evaluates the tree with :mod:`math`
        (about three times cheaper per call than numpy's scalars: what a controller's inner
        loop wants); for the others, the sympy-built function.

        Examples
        --------
        >>> f = Formula("0.5*sin(t)", ["t"]).scalar()
        >>> f(math.pi / 2)
        0.5
        """
        if self._numeric is not None:
            return self._numeric.scalar
        return lambda *args: self(*map(float, args))  # a float: all its arguments are

    def derivative(self, variable: str, order: int = 1) -> Formula:
        """The exact derivative with respect to ``variable``, as a new formula.

        Derivatives of the piecewise-constant functions ``floor``, ``ceil`` and ``sign`` and
        the Dirac deltas of kinks (``abs``, ``min``, ``max``) are taken as 0, their value
        almost everywhere.

        Examples
        --------
        >>> Formula("t**3", ["t"]).derivative("t", 2)
        Formula('6*t', variables=('t',))
        """
        if variable not in self.variables:
            raise FormulaError(
                f"cannot differentiate formula {quote(self.text)} with respect to "
                f"{variable!r}: variables are {', '.join(self.variables) or 'none'}"
            )
        if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 0:
            raise FormulaError(f"derivative order must be an integer >= 0, got {order!r}")
        if order == 0:
            return Formula.from_expr(self.expr, self.variables)
        symbol = self.symbols[self.variables.index(variable)]
        result = sympy.diff(self.expr, symbol, int(order))
        result = result.replace(
            lambda e: (
                isinstance(e, sympy.Derivative)
                and isinstance(e.expr, sympy.floor | sympy.ceiling | sympy.sign)
            ),
            lambda e: sympy.S.Zero,
        )
        result = result.replace(sympy.DiracDelta, lambda *a: sympy.S.Zero)
        result = result.replace(lambda e: isinstance(e, sympy.Subs), lambda e: e.doit())
        return Formula.from_expr(result, self.variables)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_func"] = None
        state["_numeric"] = self._numeric is not None  # closures do not pickle: rebuilt
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        numeric = state.pop("_numeric", False)
        self.__dict__.update(state)
        self._func = None
        self._numeric = None
        if numeric:
            self._numeric = (number_form(float(self.text)) if self.__dict__.get("_number")
                             else numeric_form_of(self.text, self.variables))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Formula):
            return NotImplemented
        return self.variables == other.variables and self.expr == other.expr

    def __hash__(self) -> int:
        return hash((self.variables, self.expr))

    def __repr__(self) -> str:
        return f"Formula({self.text!r}, variables={self.variables!r})"

    def __str__(self) -> str:
        return self.text


def constant(text: str | float | int) -> float:
    """Evaluate a formula with no variables to a finite real float.

    Numbers pass through (as floats); non-finite or complex results are refused.

    Examples
    --------
    >>> constant("pi/4")
    0.7853981633974483
    >>> constant(2)
    2.0
    >>> constant("sqrt(-1)")
    Traceback (most recent call last):
    ...
    coopgvf.errors.FormulaError: formula 'sqrt(-1)' is not a real number (it evaluates to I)
    """
    if isinstance(text, Formula):
        return text.value()
    if _is_number(text):
        value = _as_float(text)
        if not math.isfinite(value):
            raise FormulaError(f"constant {text!r} is not a finite number")
        return value
    if not isinstance(text, str):
        raise FormulaError(f"a constant must be a string or a number, got {type(text).__name__}")
    return Formula(text).value()
