"""Building sympy expressions from a checked syntax tree, with size checks on the way.

:func:`parse` reads the text (:mod:`coopgvf.model.formula.syntax`), then :class:`_Builder` turns the
tree into a sympy expression node by node, refusing numbers too large to compute with and
undefined values as soon as they appear. Nothing in the text is ever passed to ``eval``,
``exec``, :func:`sympy.sympify` or :func:`sympy.parse_expr`.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping, Sequence

from coopgvf.errors import FormulaError
from coopgvf.model.formula.lazy import sympy
from coopgvf.model.formula.limits import MAX_EXPONENT, MAX_LOG10, MAX_NUMBER_LOG10
from coopgvf.model.formula.messages import formula_error, quote
from coopgvf.model.formula.names import (
    ALLOWED_CONSTANTS,
    ALLOWED_FUNCTIONS,
    check_variables,
    real_symbols,
)
from coopgvf.model.formula.sizes import log10_abs, number_too_big, undefined_values
from coopgvf.model.formula.syntax import check_whitelist, syntax_tree

__all__ = ["parse"]

# Functions whose result grows exponentially with the argument.
_EXPONENTIAL = frozenset({"exp", "sinh", "cosh"})
# Functions for which sympy evaluates numeric arguments eagerly (integer parts, signs,
# comparisons): their numeric arguments are size-checked before sympy sees them.
_EAGER = frozenset({"floor", "ceil", "sign", "abs", "min", "max", "atan2"})

_LOG10_E = math.log10(math.e)
_TOLERANCE = 1e-9  # slack for rounding in the size estimates (10**300 must pass)


class _Builder:
    """Turn a validated AST into a sympy expression, checking sizes on the way."""

    def __init__(self, text: str, names: Mapping[str, sympy.Expr]) -> None:
        self.text = text
        self.names = names
        self.checked: set[sympy.Basic] = set()

    def fail(self, message: str) -> FormulaError:
        return formula_error(self.text, message)

    # -- size checks -------------------------------------------------------------------
    def check_result(self, expr: sympy.Expr) -> sympy.Expr:
        stack: list[sympy.Basic] = [expr]
        while stack:
            node = stack.pop()
            if node in self.checked:
                continue  # checked with all its subexpressions when it was built
            if node in undefined_values():
                raise self.fail("undefined value (division by zero or similar)")
            if number_too_big(node):
                raise self.fail(f"constant too large (more than {MAX_NUMBER_LOG10} digits)")
            if isinstance(node, sympy.exp):
                self.check_exponential("exp", node.args[0])
            if not node.is_Atom:
                self.checked.add(node)
                stack.extend(node.args)
        return expr

    def check_exponential(self, name: str, arg: sympy.Expr) -> None:
        if not arg.is_number:
            return
        mag = log10_abs(arg)
        if mag is None:
            raise self.fail(f"cannot estimate the size of the argument of {name}()")
        if mag > math.log10(MAX_LOG10 / _LOG10_E) + _TOLERANCE:
            raise self.fail(f"constant too large: {name}() beyond 1e{MAX_LOG10}")

    def check_power(self, base: sympy.Expr, exponent: sympy.Expr) -> None:
        if not exponent.is_number:
            return
        exp_mag = log10_abs(exponent)
        if exp_mag is None:
            raise self.fail("cannot estimate the size of an exponent")
        if exp_mag > math.log10(MAX_EXPONENT) + _TOLERANCE:
            raise self.fail(f"exponent too large (at most {MAX_EXPONENT} in absolute value)")
        if not base.is_number or exp_mag == -math.inf:
            return
        base_mag = log10_abs(base)
        if base_mag is None:
            raise self.fail("cannot estimate the size of the base of a power")
        if base_mag == -math.inf:  # 0 ** x
            return
        magnitude = 10.0**exp_mag * abs(base_mag)
        if magnitude > MAX_LOG10 * (1 + _TOLERANCE):
            raise self.fail(f"constant too large (about 1e{magnitude:.0f}; at most 1e{MAX_LOG10})")

    def eager_argument(self, name: str, arg: sympy.Expr) -> sympy.Expr:
        """A numeric argument of floor, sign, min, ... evaluated to a float beforehand.

        Given an exact numeric expression, sympy decides integer parts, signs and
        comparisons symbolically, which can take unbounded time (``floor(log(10**399) *
        10**300)`` makes it simplify ``(10**399)**(10**300)``). A float with 30 significant
        digits beyond the integer part decides them at once.
        """
        if not arg.is_number or isinstance(arg, sympy.Number):
            return arg
        mag = log10_abs(arg)
        if mag is None:
            raise self.fail(f"cannot evaluate the argument of {name}()")
        if mag > MAX_NUMBER_LOG10:
            raise self.fail(f"constant too large in the argument of {name}()")
        approx = arg.evalf(int(max(mag, 0.0)) + 30)
        re_part, im_part = approx.as_real_imag()
        if not (isinstance(re_part, sympy.Number) and isinstance(im_part, sympy.Number)):
            raise self.fail(f"cannot evaluate the argument of {name}()")
        return approx

    def power(self, base: sympy.Expr, exponent: sympy.Expr) -> sympy.Expr:
        self.check_power(base, exponent)
        return sympy.Pow(base, exponent)

    # -- tree walk -----------------------------------------------------------------------
    def build(self, node: ast.AST) -> sympy.Expr:
        if isinstance(node, ast.BinOp):
            # Walk the left spine iteratively: long chains such as 1+2+3+... stay shallow.
            chain: list[ast.BinOp] = []
            while isinstance(node, ast.BinOp):
                chain.append(node)
                node = node.left
            result = self.build(node)
            for binop in reversed(chain):
                result = self.binop(binop.op, result, self.build(binop.right))
            return result
        if isinstance(node, ast.UnaryOp):
            operand = self.build(node.operand)
            return self.check_result(-operand if isinstance(node.op, ast.USub) else operand)
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, int):
                return sympy.Integer(value)
            return sympy.Float(value)
        if isinstance(node, ast.Name):
            return self.names[node.id]
        if isinstance(node, ast.Call):
            assert isinstance(node.func, ast.Name)
            return self.call(node.func.id, [self.build(arg) for arg in node.args])
        raise AssertionError(f"unvalidated node {type(node).__name__}")  # pragma: no cover

    def binop(self, op: ast.operator, left: sympy.Expr, right: sympy.Expr) -> sympy.Expr:
        if isinstance(op, ast.Add):
            result = left + right
        elif isinstance(op, ast.Sub):
            result = left - right
        elif isinstance(op, ast.Mult):
            result = left * right
        elif isinstance(op, ast.Div):
            if right.is_Number and right == 0:  # other zeros give zoo, refused below
                raise self.fail("division by zero")
            result = left / right
        else:
            assert isinstance(op, ast.Pow)
            result = self.power(left, right)
        return self.check_result(result)

    def call(self, name: str, args: list[sympy.Expr]) -> sympy.Expr:
        if name in _EXPONENTIAL:
            self.check_exponential(name, args[0])
        if name in _EAGER:
            args = [self.eager_argument(name, arg) for arg in args]
        if name == "sqrt":
            result = self.power(args[0], sympy.S.Half)
        else:
            result = ALLOWED_FUNCTIONS[name](*args)
        return self.check_result(result)


def parse(text: str, variables: Sequence[str] = ()) -> sympy.Expr:
    """Parse a formula into a sympy expression, without ever evaluating the text.

    Parameters
    ----------
    text : str
        The formula, e.g. ``"0.5*sin(t)"``. Allowed: int and float literals, the
        ``variables``, the constants ``pi`` and ``e``, the operators ``+ - * / **`` (and
        unary ``+ -``), parentheses, and calls of the functions in
        :data:`ALLOWED_FUNCTIONS` with positional arguments.
    variables : sequence of str, optional
        Names the formula may use; each becomes ``sympy.Symbol(name, real=True)``. A single
        string is taken as one name.

    Returns
    -------
    sympy.Expr
        The expression; integer literals stay exact (``1/3`` is a Rational).

    Raises
    ------
    FormulaError
        For anything outside the whitelist, syntax errors (with the column), unknown names
        or functions, texts longer than 1000 characters, nesting deeper than 50 levels
        (brackets, or nested operands other than the left operand of a binary operator),
        integer literals of more than 100 digits, numeric exponents beyond 1000 in absolute
        value, numeric powers and exponentials beyond ``1e300`` (or below ``1e-300``) and
        undefined values such as ``1/0``. Every message quotes the formula.

    Examples
    --------
    >>> parse("pi/4")
    pi/4
    >>> parse("0.5*sin(t)", ["t"])
    0.5*sin(t)
    >>> parse("2**-1")
    1/2
    >>> parse("__import__('os').system('ls')")
    Traceback (most recent call last):
    ...
    coopgvf.errors.FormulaError: attribute access is not allowed in formula \
'__import__('os').system('ls')'
    """
    names = check_variables(variables)
    if not isinstance(text, str):
        raise FormulaError(f"a formula must be a string, got {type(text).__name__}")
    return build_expr(checked_tree(text, names), text, names)


def checked_tree(text: str, names: tuple[str, ...]) -> ast.Expression:
    """The syntax tree of ``text``, checked against the whitelist (no sympy involved)."""
    tree = syntax_tree(text)
    check_whitelist(tree, text, (*names, *ALLOWED_CONSTANTS))
    return tree


def build_expr(tree: ast.Expression, text: str, names: tuple[str, ...]) -> sympy.Expr:
    """The sympy expression of a checked tree, with the size checks."""
    symbols = dict(zip(names, real_symbols(names), strict=True))
    builder = _Builder(text, {**symbols, **ALLOWED_CONSTANTS})
    try:
        expr = builder.build(tree.body)
        return builder.check_result(expr)
    except FormulaError:
        raise
    except Exception as exc:  # sympy refusing an operation, e.g. min() of complex numbers
        raise FormulaError(f"cannot build formula {quote(text)}: {exc}") from None
