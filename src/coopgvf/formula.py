"""Safe formulas given as text: parsed from a whitelist, never evaluated as Python.

Scenario files are untrusted text. The numbers and functions they contain ("pi/4",
"0.5*sin(t)", "2*cos(theta)") are turned into sympy expressions by walking the syntax tree
that :func:`ast.parse` builds, accepting only a small whitelist of node types (numbers, the
given variables, the constants ``pi`` and ``e``, the operators ``+ - * / **`` and calls of a
few named mathematical functions). Nothing in the text is ever passed to ``eval``, ``exec``,
:func:`sympy.sympify` or :func:`sympy.parse_expr`.

Sizes are bounded before sympy computes anything expensive: the text length, the nesting
depth, the number of digits of integer literals and the magnitude of numeric powers and
exponentials, so that inputs such as ``9**9**9`` are refused at once instead of hanging.

The numeric evaluator of a :class:`Formula` is produced by :func:`sympy.lambdify` from the
expression built here (not from the text), so it is as safe as the whitelist.
"""

from __future__ import annotations

import ast
import keyword
import math
import numbers
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from coopgvf.errors import FormulaError
from coopgvf.formula_numeric import NumericFormula, compile_numeric


class _Lazy:
    """A module imported on first use: sympy takes about 0.2 s to import, and a run whose
    formulas are simple enough for :mod:`coopgvf.formula_numeric` never needs it."""

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:
        import importlib

        module = importlib.import_module(self._name)
        globals()[self._name] = module  # later uses find the module itself
        return getattr(module, attr)


sympy: Any = _Lazy("sympy")
mpmath: Any = _Lazy("mpmath")


class _SympyNames(Mapping):
    """A read-only mapping of formula names to sympy objects, fetched on first use."""

    def __init__(self, names: Mapping[str, str]) -> None:
        self._names = MappingProxyType(dict(names))

    def __getitem__(self, key: str) -> Any:
        return getattr(sympy, self._names[key])

    def __contains__(self, key: object) -> bool:
        return key in self._names

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({dict(self._names)!r})"

__all__ = [
    "ALLOWED_CONSTANTS",
    "ALLOWED_FUNCTIONS",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_INT_DIGITS",
    "MAX_LENGTH",
    "MAX_LOG10",
    "Formula",
    "constant",
    "parse",
]

#: Longest formula text accepted, in characters.
MAX_LENGTH = 1000
#: Deepest nesting accepted: brackets, and levels of the expression tree (see :func:`parse`).
MAX_DEPTH = 50
#: Most digits an integer literal may have.
MAX_INT_DIGITS = 100
#: Largest absolute value of a numeric exponent.
MAX_EXPONENT = 1000
#: Largest ``|log10|`` of a numeric power or exponential (``10**300`` is fine, ``10**301`` not).
MAX_LOG10 = 300
#: Largest ``|log10|`` of any number appearing in a parsed expression (a looser guard that
#: catches large numbers built by products and sums rather than powers).
_MAX_NUMBER_LOG10 = 400

ALLOWED_FUNCTIONS: Mapping[str, Callable[..., sympy.Expr]] = _SympyNames(
    {
        "sin": "sin",
        "cos": "cos",
        "tan": "tan",
        "asin": "asin",
        "acos": "acos",
        "atan": "atan",
        "atan2": "atan2",
        "sinh": "sinh",
        "cosh": "cosh",
        "tanh": "tanh",
        "exp": "exp",
        "log": "log",
        "sqrt": "sqrt",
        "abs": "Abs",
        "sign": "sign",
        "floor": "floor",
        "ceil": "ceiling",
        "min": "Min",
        "max": "Max",
    }
)
"""Functions a formula may call, by name, with the sympy function each one builds."""

ALLOWED_CONSTANTS: Mapping[str, sympy.Expr] = _SympyNames({"pi": "pi", "e": "E"})
"""Named constants a formula may use."""

# (least, most) number of positional arguments; None means no upper bound.
_ARITY: Mapping[str, tuple[int, int | None]] = MappingProxyType(
    {
        name: {"atan2": (2, 2), "min": (2, None), "max": (2, None)}.get(name, (1, 1))
        for name in ALLOWED_FUNCTIONS
    }
)
# Functions whose result grows exponentially with the argument.
_EXPONENTIAL = frozenset({"exp", "sinh", "cosh"})
# Functions for which sympy evaluates numeric arguments eagerly (integer parts, signs,
# comparisons): their numeric arguments are size-checked before sympy sees them.
_EAGER = frozenset({"floor", "ceil", "sign", "abs", "min", "max", "atan2"})

_LOG10_E = math.log10(math.e)
_IMAG_NOISE = 1e-15  # relative imaginary parts this small are rounding noise of evalf
_TOLERANCE = 1e-9  # slack for rounding in the size estimates (10**300 must pass)
_LOG10_2 = math.log10(2.0)


def _undefined() -> tuple:
    """sympy's undefined values (complex infinity, nan, +-oo)."""
    return (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


_BINOP_NAMES = {
    ast.BitXor: "^",
    ast.BitOr: "|",
    ast.BitAnd: "&",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
}
_BINOP_HINTS = {
    ast.BitXor: "; use ** for powers",
    ast.FloorDiv: "; use floor(a / b)",
}
_CONSTRUCT_NAMES: dict[type, str] = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscripts (indexing)",
    ast.Slice: "slices",
    ast.Lambda: "lambda expressions",
    ast.Compare: "comparisons",
    ast.BoolOp: "boolean operators (and, or)",
    ast.IfExp: "conditional expressions (a if c else b)",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Set: "sets",
    ast.Dict: "dictionaries",
    ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.GeneratorExp: "generator expressions",
    ast.NamedExpr: "assignment expressions (:=)",
    ast.Starred: "starred arguments (*args)",
    ast.JoinedStr: "f-strings",
    ast.FormattedValue: "f-strings",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
}


def _quote(text: str) -> str:
    """Quote a formula text for an error message (very long texts are shortened)."""
    if len(text) > 200:
        text = text[:120] + "..." + text[-40:]
    return f"'{text}'"


def _short(expr: sympy.Basic) -> str:
    """A sympy expression as text for a message, shortened if long."""
    try:
        text = str(expr)
    except ValueError:  # integers too long to print
        return "<a very long expression>"
    return text if len(text) <= 80 else text[:60] + "..."


def _fail(text: str, message: str) -> FormulaError:
    return FormulaError(f"{message} in formula {_quote(text)}")


# ----------------------------------------------------------------------------- variables


def _check_variables(variables: Sequence[str] | str) -> tuple[str, ...]:
    """Validate variable names; a single string is one name."""
    if isinstance(variables, str):
        variables = (variables,)
    try:
        names = tuple(variables)
    except TypeError:
        raise FormulaError(
            f"variables must be a sequence of names, got {type(variables).__name__}"
        ) from None
    for name in names:
        if not isinstance(name, str) or not name.isidentifier():
            raise FormulaError(f"invalid variable name {name!r}: must be an identifier")
        if name in ALLOWED_CONSTANTS or name in ALLOWED_FUNCTIONS:
            raise FormulaError(
                f"invalid variable name {name!r}: it is the name of a constant or function"
            )
        if keyword.iskeyword(name) or not name.isascii():
            raise FormulaError(f"invalid variable name {name!r}")
    if len(set(names)) != len(names):
        raise FormulaError(f"duplicate variable names in {list(names)!r}")
    return names


def _symbols(names: Sequence[str]) -> tuple[sympy.Symbol, ...]:
    return tuple(sympy.Symbol(name, real=True) for name in names)


# ----------------------------------------------------------------------------- sizes


def _log10_abs(value: sympy.Expr) -> float | None:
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
    if value in _undefined():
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
            parts.append(_log10_abs(part))
        else:  # oo, nan, ...
            return None
    if any(p is None for p in parts):
        return None
    return max(parts)  # type: ignore[type-var]


def _number_too_big(node: sympy.Basic) -> bool:
    """True when a sympy number has more than ~400 decimal digits (either way for ratios)."""
    limit_bits = _MAX_NUMBER_LOG10 / _LOG10_2
    if isinstance(node, sympy.Rational):
        return int(node.p).bit_length() > limit_bits or int(node.q).bit_length() > limit_bits
    if isinstance(node, sympy.Float):
        mpf = node._mpf_
        if len(mpf) == 4 and mpf[1]:
            return mpf[2] + mpf[3] > limit_bits
    return False


class _Builder:
    """Turn a validated AST into a sympy expression, checking sizes on the way."""

    def __init__(self, text: str, names: Mapping[str, sympy.Expr]) -> None:
        self.text = text
        self.names = names
        self.checked: set[sympy.Basic] = set()

    def fail(self, message: str) -> FormulaError:
        return _fail(self.text, message)

    # -- size checks -------------------------------------------------------------------
    def check_result(self, expr: sympy.Expr) -> sympy.Expr:
        stack: list[sympy.Basic] = [expr]
        while stack:
            node = stack.pop()
            if node in self.checked:
                continue  # checked with all its subexpressions when it was built
            if node in _undefined():
                raise self.fail("undefined value (division by zero or similar)")
            if _number_too_big(node):
                raise self.fail(f"constant too large (more than {_MAX_NUMBER_LOG10} digits)")
            if isinstance(node, sympy.exp):
                self.check_exponential("exp", node.args[0])
            if not node.is_Atom:
                self.checked.add(node)
                stack.extend(node.args)
        return expr

    def check_exponential(self, name: str, arg: sympy.Expr) -> None:
        if not arg.is_number:
            return
        mag = _log10_abs(arg)
        if mag is None:
            raise self.fail(f"cannot estimate the size of the argument of {name}()")
        if mag > math.log10(MAX_LOG10 / _LOG10_E) + _TOLERANCE:
            raise self.fail(f"constant too large: {name}() beyond 1e{MAX_LOG10}")

    def check_power(self, base: sympy.Expr, exponent: sympy.Expr) -> None:
        if not exponent.is_number:
            return
        exp_mag = _log10_abs(exponent)
        if exp_mag is None:
            raise self.fail("cannot estimate the size of an exponent")
        if exp_mag > math.log10(MAX_EXPONENT) + _TOLERANCE:
            raise self.fail(f"exponent too large (at most {MAX_EXPONENT} in absolute value)")
        if not base.is_number or exp_mag == -math.inf:
            return
        base_mag = _log10_abs(base)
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
        mag = _log10_abs(arg)
        if mag is None:
            raise self.fail(f"cannot evaluate the argument of {name}()")
        if mag > _MAX_NUMBER_LOG10:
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


# ----------------------------------------------------------------------------- validation


def _children(node: ast.AST) -> Iterator[tuple[ast.AST, bool]]:
    """Children of an allowed node, each with whether it adds a nesting level."""
    if isinstance(node, ast.BinOp):
        yield node.left, False  # left-associative chains do not nest
        yield node.right, True
    elif isinstance(node, ast.UnaryOp):
        yield node.operand, True
    elif isinstance(node, ast.Call):
        for arg in node.args:
            yield arg, True
    elif isinstance(node, ast.Expression):
        yield node.body, True


def _check_node(node: ast.AST, text: str, allowed_names: Sequence[str]) -> None:
    """Refuse a node that is not in the whitelist."""
    if isinstance(node, ast.BinOp):
        if not isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
            symbol = _BINOP_NAMES.get(type(node.op), type(node.op).__name__)
            hint = _BINOP_HINTS.get(type(node.op), "")
            raise _fail(text, f"operator {symbol} is not allowed{hint}")
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.UAdd | ast.USub):
            symbol = "not" if isinstance(node.op, ast.Not) else "~"
            raise _fail(text, f"operator {symbol} is not allowed")
    elif isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or value is None:
            raise _fail(text, f"the constant {value} is not allowed")
        if isinstance(value, str | bytes):
            raise _fail(text, "strings are not allowed")
        if isinstance(value, complex):
            raise _fail(text, "complex numbers are not allowed")
        if isinstance(value, int):
            if len(str(abs(value))) > MAX_INT_DIGITS:
                raise _fail(text, f"integer literal with more than {MAX_INT_DIGITS} digits")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise _fail(text, "number literal out of range")
        else:
            raise _fail(text, f"the constant {value!r} is not allowed")
    elif isinstance(node, ast.Name):
        if node.id not in allowed_names:
            if node.id in ALLOWED_FUNCTIONS:
                raise _fail(
                    text, f"function '{node.id}' used without arguments (call it as {node.id}(...))"
                )
            raise FormulaError(
                f"unknown symbol '{node.id}' in formula {_quote(text)}; "
                f"allowed: {', '.join(allowed_names)}"
            )
    elif isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Attribute):
            raise _fail(text, "attribute access is not allowed")
        if not isinstance(func, ast.Name):
            raise _fail(text, "only calls of named functions are allowed")
        if func.id not in ALLOWED_FUNCTIONS:
            raise FormulaError(
                f"unknown function '{func.id}' in formula {_quote(text)}; "
                f"allowed functions: {', '.join(sorted(ALLOWED_FUNCTIONS))}"
            )
        if node.keywords:
            raise _fail(text, f"keyword arguments are not allowed (in the call of {func.id})")
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise _fail(text, "starred arguments (*args) are not allowed")
        least, most = _ARITY[func.id]
        count = len(node.args)
        if count < least or (most is not None and count > most):
            if most is None:
                wanted = f"at least {least} arguments"
            else:
                wanted = f"{least} argument" + ("s" if least != 1 else "")
            raise _fail(text, f"function '{func.id}' takes {wanted}, got {count}")
    elif not isinstance(node, ast.Expression):
        construct = _CONSTRUCT_NAMES.get(type(node), f"the construct {type(node).__name__}")
        verb = "is" if construct in {"attribute access", "await", "yield"} else "are"
        raise _fail(text, f"{construct} {verb} not allowed")


def _validate(tree: ast.AST, text: str, allowed_names: Sequence[str]) -> None:
    """Check every node of the tree against the whitelist and the depth limit (iteratively)."""
    stack: list[tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise _fail(text, f"nesting too deep (more than {MAX_DEPTH} levels)")
        _check_node(node, text, allowed_names)
        children = [(child, depth + int(nests)) for child, nests in _children(node)]
        stack.extend(reversed(children))  # visit left to right: report the leftmost problem


def _bracket_depth(text: str) -> int:
    depth = deepest = 0
    for char in text:
        if char in "([{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in ")]}":
            depth -= 1
    return deepest


def _syntax_tree(text: str) -> ast.Expression:
    """Check the raw text and parse it with :func:`ast.parse` (which does not evaluate)."""
    if len(text) > MAX_LENGTH:
        raise _fail(text, f"text too long ({len(text)} characters; at most {MAX_LENGTH})")
    stripped = text.strip()
    if not stripped:
        raise FormulaError(f"empty formula {_quote(text)}")
    if _bracket_depth(stripped) > MAX_DEPTH:
        raise _fail(text, f"nesting too deep (more than {MAX_DEPTH} levels of brackets)")
    lead = len(text) - len(text.lstrip())
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tree = ast.parse(stripped, mode="eval")
    except SyntaxError as exc:
        where = ""
        if exc.offset is not None:
            if exc.lineno is not None and exc.lineno > 1:
                where = f" at line {exc.lineno}, column {exc.offset}"
            elif exc.offset < 1:  # reported at the end of the input
                where = f" at column {len(stripped) + 1 + lead} (end of formula)"
            else:
                where = f" at column {exc.offset + lead}"
        raise FormulaError(f"syntax error in formula {_quote(text)}{where}: {exc.msg}") from None
    except (RecursionError, MemoryError):
        raise _fail(text, "nesting too deep") from None
    except Exception as exc:  # e.g. null bytes, unencodable characters
        raise FormulaError(f"cannot read formula {_quote(text)}: {exc}") from None
    return tree


# ----------------------------------------------------------------------------- public API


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
    names = _check_variables(variables)
    if not isinstance(text, str):
        raise FormulaError(f"a formula must be a string, got {type(text).__name__}")
    tree = _syntax_tree(text)
    allowed = (*names, *ALLOWED_CONSTANTS)
    _validate(tree, text, allowed)
    symbols = dict(zip(names, _symbols(names), strict=True))
    builder = _Builder(text, {**symbols, **ALLOWED_CONSTANTS})
    try:
        expr = builder.build(tree.body)
        return builder.check_result(expr)
    except FormulaError:
        raise
    except Exception as exc:  # sympy refusing an operation, e.g. min() of complex numbers
        raise FormulaError(f"cannot build formula {_quote(text)}: {exc}") from None


def _is_number(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _real_value(expr: sympy.Expr, text: str) -> float:
    """Evaluate a constant expression to a finite real float."""
    if expr.has(*_undefined()):
        raise FormulaError(f"formula {_quote(text)} is undefined (it evaluates to {_short(expr)})")
    try:
        re_part, im_part = expr.evalf(20).as_real_imag()
    except Exception as exc:
        raise FormulaError(
            f"cannot evaluate formula {_quote(text)}: {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(re_part, sympy.Number) or not isinstance(im_part, sympy.Number):
        raise FormulaError(f"cannot evaluate formula {_quote(text)} to a number")
    if im_part != 0 and not abs(im_part) <= _IMAG_NOISE * abs(re_part):
        raise FormulaError(
            f"formula {_quote(text)} is not a real number (it evaluates to {_short(expr)})"
        )
    try:
        value = float(re_part)
    except (OverflowError, TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        raise FormulaError(f"formula {_quote(text)} does not evaluate to a finite number")
    return value


_STEP_NAME = "_coopgvf_heaviside"


def _heaviside(u: Any, at_zero: Any = 0.5) -> Any:
    """Numpy Heaviside step (the value at 0 defaults to 1/2, as in sympy)."""
    return np.heaviside(u, at_zero)


def _numeric_form(expr: sympy.Expr) -> sympy.Expr:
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
        step = sympy.Function(_STEP_NAME)
        expr = expr.replace(sympy.Heaviside, lambda *args: step(*args))
    return expr


def _numeric(text: str, names: tuple[str, ...]) -> NumericFormula | None:
    """The sympy-free numeric form of ``text`` when it has one (None: sympy decides).

    Checks the text exactly as :func:`parse` does first, so errors are the same.
    """
    tree = _syntax_tree(text)
    _validate(tree, text, (*names, *ALLOWED_CONSTANTS))
    return compile_numeric(tree, names)


def _number_form(number: float) -> NumericFormula:
    return NumericFormula(lambda *values: number, (), number)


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
        names = _check_variables(variables)
        if isinstance(text, str):
            numeric = _numeric(text, names)
            if numeric is not None:  # values need no sympy; the expression is built on demand
                self._setup(text, None, names)
                self._numeric = numeric
                return
            expr = parse(text, names)
        elif _is_number(text):
            try:
                number = float(text)  # type: ignore[arg-type]
            except (OverflowError, ValueError, TypeError):
                number = math.nan
            if not math.isfinite(number):
                raise FormulaError(f"formula {_quote(repr(text))} is not a finite number")
            self._setup(repr(number), None, names)
            self._number = True
            self._numeric = _number_form(number)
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
            self._syms = _symbols(self.variables)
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
        names = _check_variables(variables)
        if isinstance(expr, int | float) and not isinstance(expr, bool):
            expr = sympy.Integer(expr) if isinstance(expr, int) else sympy.Float(expr)
        if not isinstance(expr, sympy.Expr):
            raise FormulaError(f"expected a sympy expression, got {type(expr).__name__}")
        real = dict(zip(names, _symbols(names), strict=True))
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

        Simple formulas are evaluated in floating point (:mod:`coopgvf.formula_numeric`),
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
                f"formula {_quote(self.text)} is not a constant: it depends on {', '.join(used)}"
            )
        if self._numeric is not None:
            return float(self._numeric.value)  # type: ignore[arg-type]
        return _real_value(self.expr, self.text)

    def _compiled(self) -> Callable[..., Any]:
        if self._func is None and self._numeric is not None:
            self._func = self._numeric.evaluate
        if self._func is None:
            try:
                self._func = sympy.lambdify(
                    self.symbols,
                    _numeric_form(self.expr),
                    modules=[{_STEP_NAME: _heaviside}, "numpy"],
                    dummify=True,
                )
            except Exception as exc:
                raise FormulaError(
                    f"formula {_quote(self.text)} cannot be evaluated numerically: {exc}"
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
                f"formula {_quote(self.text)} takes {len(self.variables)} argument(s) "
                f"({', '.join(self.variables)}), got {len(args)}"
            )
        function = self._compiled()
        if self._numeric is not None and all(type(a) is float for a in args):
            return float(function(*args))  # scalar in, scalar out (no complex values here)
        arrays = [np.asarray(arg, dtype=float) for arg in args]
        shape = np.broadcast_shapes(*(a.shape for a in arrays)) if arrays else ()
        try:
            out = np.asarray(function(*arrays))
        except (TypeError, ValueError) as exc:  # e.g. atan2 of a complex constant
            raise FormulaError(
                f"cannot evaluate formula {_quote(self.text)}: {type(exc).__name__}: {exc}"
            ) from None
        if np.iscomplexobj(out):
            if np.any(out.imag != 0):
                raise FormulaError(f"formula {_quote(self.text)} gave a complex value")
            out = out.real
        if out.shape != shape or out.dtype != np.float64:
            out = np.array(np.broadcast_to(out, shape), dtype=float)
        if shape == ():
            return float(out)
        return out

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
                f"cannot differentiate formula {_quote(self.text)} with respect to "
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
            self._numeric = (_number_form(float(self.text)) if self.__dict__.get("_number")
                             else _numeric(self.text, self.variables))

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
        try:
            value = float(text)  # type: ignore[arg-type]
        except (OverflowError, ValueError, TypeError):
            value = math.nan
        if not math.isfinite(value):
            raise FormulaError(f"constant {text!r} is not a finite number")
        return value
    if not isinstance(text, str):
        raise FormulaError(f"a constant must be a string or a number, got {type(text).__name__}")
    return Formula(text).value()
