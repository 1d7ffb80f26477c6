"""Numeric evaluation of simple formulas without sympy.

Importing sympy costs about 0.2 s, more than a whole small run. Most formulas in scenario files
are simple (``"0.5*sin(t)"``, ``"pi/4"``, ``"1 + 0.2*t"``), and a run needs only their values.
For those, :func:`compile_numeric` turns the syntax tree, already checked against the
whitelist by :mod:`coopgvf.model.formula`, into a tree of numpy calls. Symbolic work (derivatives,
the sympy expression) still goes through sympy, imported when it is first needed.

The numeric form is used only where it provably agrees with the sympy pipeline, and the
function returns ``None`` (sympy decides) otherwise:

- numbers: integers below ``2**53`` and floats; every constant part must evaluate to a finite
  real number of magnitude within ``[1e-150, 1e150]`` (or exactly 0);
- operators ``+ - * /`` and ``**`` with a constant exponent; functions ``sin cos tan exp log
  sqrt abs sinh cosh tanh atan``; the others (``floor``, ``sign``, ``min``, ``atan2``...) need
  sympy's rules for their special points;
- every part that depends on a variable must take at least two different finite values at a
  fixed set of sample points: a part that sympy could simplify to a constant (``t - t``,
  ``0*t``, so ``1/(t - t)`` which sympy refuses) never takes the numeric form.

Values agree with sympy's evaluator to rounding (sympy may reorder operations and keep
rationals exact); tests check the two on random formulas.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["NumericFormula", "compile_numeric"]

# each function as a numpy ufunc (arrays) and as its math twin (one float: about 3x cheaper
# per call, which matters in the on-board controller's inner loop)
_FUNCTIONS: dict[str, tuple[Callable[[Any], Any], Callable[[float], float]]] = {
    "sin": (np.sin, math.sin),
    "cos": (np.cos, math.cos),
    "tan": (np.tan, math.tan),
    "exp": (np.exp, math.exp),
    "log": (np.log, math.log),
    "sqrt": (np.sqrt, math.sqrt),
    "abs": (np.abs, abs),
    "sinh": (np.sinh, math.sinh),
    "cosh": (np.cosh, math.cosh),
    "tanh": (np.tanh, math.tanh),
    "atan": (np.arctan, math.atan),
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_OPERATORS: dict[type, Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
# sample points of the variables (irrational, both signs, inside [-1, 1] and beyond)
_SAMPLES = (0.3183098861837907, -0.5772156649015329, 0.7071067811865476, 1.4142135623730951,
            -1.618033988749895, 2.718281828459045, 0.9, -0.2)
_MAX_INT = 2**53
_MAX_EXPONENT = 64
_BIG, _SMALL = 1e150, 1e-150

Evaluator = Callable[[Sequence[Any]], Any]


class _Decline(Exception):
    """The formula is outside the numeric subset: sympy decides."""


@dataclass(frozen=True)
class _Node:
    fn: Evaluator  # values from the variables' values (numpy: scalars or arrays)
    const: float | None  # the value, for a part with no variable
    samples: np.ndarray | None  # values at the sample points, for a part with variables
    scalar: Evaluator  # the same from floats with math (raises where numpy gives nan/inf)


@dataclass(frozen=True)
class NumericFormula:
    """A formula evaluated with numpy calls.

    Attributes
    ----------
    evaluate : callable
        ``evaluate(*values)``, one value (scalar or array) per variable.
    used : tuple of str
        The variables the formula depends on.
    value : float or None
        The value of a constant formula.
    scalar : callable
        ``scalar(*floats)``: the value at one point as a float, the same tree evaluated with
        :mod:`math` (one float each way: about three times cheaper per call than numpy's
        scalars); where :mod:`math` refuses (a domain or overflow error, a division by zero,
        a complex power) it gives numpy's value. Equal to ``float(evaluate(*floats))`` to
        rounding (``tests/test_formula.py``).
    """

    evaluate: Callable[..., Any]
    used: tuple[str, ...]
    value: float | None
    scalar: Callable[..., float]

    @property
    def is_constant(self) -> bool:
        return self.value is not None


def _constant(value: float) -> _Node:
    value = float(value)
    if not math.isfinite(value) or (value != 0 and not _SMALL <= abs(value) <= _BIG):
        raise _Decline
    return _Node(lambda env: value, value, None, lambda env: value)


def _varying(fn: Evaluator, samples: np.ndarray, scalar: Evaluator) -> _Node:
    finite = samples[np.isfinite(samples)]
    if finite.size < 2 or np.all(finite == finite[0]):
        raise _Decline  # constant (or undefined) wherever it is sampled: sympy decides
    return _Node(fn, None, samples, scalar)


def _build(node: ast.AST, names: tuple[str, ...], points: np.ndarray) -> _Node:
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, int) and abs(value) >= _MAX_INT:
            raise _Decline
        return _constant(value)
    if isinstance(node, ast.Name):
        if node.id in _CONSTANTS:
            return _constant(_CONSTANTS[node.id])
        j = names.index(node.id)
        return _varying(lambda env: env[j], points[j], lambda env: env[j])
    if isinstance(node, ast.UnaryOp):
        inner = _build(node.operand, names, points)
        if isinstance(node.op, ast.UAdd):
            return inner
        if inner.const is not None:
            return _constant(-inner.const)
        f, sf = inner.fn, inner.scalar
        return _varying(lambda env: -f(env), -inner.samples, lambda env: -sf(env))
    if isinstance(node, ast.BinOp):
        left = _build(node.left, names, points)
        right = _build(node.right, names, points)
        if isinstance(node.op, ast.Pow):
            return _power(left, right)
        op = _OPERATORS[type(node.op)]
        if isinstance(node.op, ast.Div) and right.const == 0:
            raise _Decline  # sympy names the division by zero
        if left.const is not None and right.const is not None:
            return _constant(op(left.const, right.const))
        lf, rf = left.fn, right.fn
        ls = left.samples if left.samples is not None else left.const
        rs = right.samples if right.samples is not None else right.const
        return _varying(lambda env: op(lf(env), rf(env)), op(ls, rs),
                        _scalar_binop(op, left, right))
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        fns = _FUNCTIONS.get(node.func.id)
        if fns is None or len(node.args) != 1:
            raise _Decline
        fn, mfn = fns
        arg = _build(node.args[0], names, points)
        if arg.const is not None:
            return _constant(fn(np.float64(arg.const)))
        af, asf = arg.fn, arg.scalar
        return _varying(lambda env: fn(af(env)), fn(arg.samples), lambda env: mfn(asf(env)))
    raise _Decline  # pragma: no cover - the whitelist admits nothing else


def _scalar_binop(op: Callable[[Any, Any], Any], left: _Node, right: _Node) -> Evaluator:
    """The float evaluator of ``left op right``, a constant side folded in (one call less)."""
    if left.const is not None:
        c, rf = left.const, right.scalar
        return lambda env: op(c, rf(env))
    lf = left.scalar
    if right.const is not None:
        c = right.const
        return lambda env: op(lf(env), c)
    rf = right.scalar
    return lambda env: op(lf(env), rf(env))


def _power(base: _Node, exponent: _Node) -> _Node:
    p = exponent.const
    if p is None or abs(p) > _MAX_EXPONENT:
        raise _Decline  # variable or large exponents: sympy's size rules
    if base.const is not None:
        if base.const < 0 and p != int(p):
            raise _Decline  # complex: sympy names it
        if base.const == 0 and p < 0:
            raise _Decline
        return _constant(math.pow(base.const, p))
    bf, sbf, pow_ = base.fn, base.scalar, math.pow  # math.pow refuses a complex result
    return _varying(lambda env: bf(env) ** p, base.samples**p, lambda env: pow_(sbf(env), p))


def compile_numeric(tree: ast.Expression, names: Sequence[str]) -> NumericFormula | None:
    """The numeric form of a formula already checked by :mod:`coopgvf.model.formula`, or None.

    Parameters
    ----------
    tree : ast.Expression
        The checked syntax tree.
    names : sequence of str
        The variable names, in argument order.

    Examples
    --------
    >>> import ast
    >>> f = compile_numeric(ast.parse("0.5*sin(t)", mode="eval"), ["t"])
    >>> float(f.evaluate(np.pi / 2)), f.used
    (0.5, ('t',))
    >>> compile_numeric(ast.parse("pi/4", mode="eval"), []).value
    0.7853981633974483
    >>> compile_numeric(ast.parse("1/(t - t)", mode="eval"), ["t"]) is None
    True
    """
    names = tuple(names)
    n = len(_SAMPLES)
    points = np.array([[_SAMPLES[(k + 3 * j) % n] for k in range(n)] for j in range(len(names))])
    try:
        with np.errstate(all="ignore"):
            root = _build(tree.body, names, points)
    except (_Decline, OverflowError, ValueError, ZeroDivisionError):
        return None
    used = tuple(sorted({node.id for node in ast.walk(tree)
                         if isinstance(node, ast.Name) and node.id in names},
                        key=names.index))
    fn, sfn = root.fn, root.scalar

    def evaluate(*values: Any) -> Any:
        return fn(values)

    def scalar(*values: float) -> float:
        try:
            return float(sfn(values))
        except (ValueError, OverflowError, ZeroDivisionError):  # numpy's nan, inf or warning
            return float(fn(tuple(map(np.float64, values))))

    return NumericFormula(evaluate, used, root.const, scalar)
