"""Reading formula text: :func:`ast.parse` (which does not evaluate) and the whitelist checks.

The text is checked before it is parsed (length, bracket depth), then every node of the syntax
tree is checked against a small whitelist: numbers, allowed names, the operators
``+ - * / **`` (and unary ``+ -``) and calls of the functions in
:data:`~coopgvf.model.formula.ALLOWED_FUNCTIONS` with positional arguments. Nothing here needs
sympy.
"""

from __future__ import annotations

import ast
import math
import warnings
from collections.abc import Iterator, Sequence

from coopgvf.errors import FormulaError
from coopgvf.model.formula.limits import MAX_DEPTH, MAX_INT_DIGITS, MAX_LENGTH
from coopgvf.model.formula.messages import formula_error, quote
from coopgvf.model.formula.names import ALLOWED_FUNCTIONS, ARITY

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
            raise formula_error(text, f"operator {symbol} is not allowed{hint}")
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.UAdd | ast.USub):
            symbol = "not" if isinstance(node.op, ast.Not) else "~"
            raise formula_error(text, f"operator {symbol} is not allowed")
    elif isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or value is None:
            raise formula_error(text, f"the constant {value} is not allowed")
        if isinstance(value, str | bytes):
            raise formula_error(text, "strings are not allowed")
        if isinstance(value, complex):
            raise formula_error(text, "complex numbers are not allowed")
        if isinstance(value, int):
            if len(str(abs(value))) > MAX_INT_DIGITS:
                raise formula_error(text, f"integer literal with more than {MAX_INT_DIGITS} digits")
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise formula_error(text, "number literal out of range")
        else:
            raise formula_error(text, f"the constant {value!r} is not allowed")
    elif isinstance(node, ast.Name):
        if node.id not in allowed_names:
            if node.id in ALLOWED_FUNCTIONS:
                raise formula_error(
                    text, f"function '{node.id}' used without arguments (call it as {node.id}(...))"
                )
            raise FormulaError(
                f"unknown symbol '{node.id}' in formula {quote(text)}; "
                f"allowed: {', '.join(allowed_names)}"
            )
    elif isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Attribute):
            raise formula_error(text, "attribute access is not allowed")
        if not isinstance(func, ast.Name):
            raise formula_error(text, "only calls of named functions are allowed")
        if func.id not in ALLOWED_FUNCTIONS:
            raise FormulaError(
                f"unknown function '{func.id}' in formula {quote(text)}; "
                f"allowed functions: {', '.join(sorted(ALLOWED_FUNCTIONS))}"
            )
        if node.keywords:
            raise formula_error(
                text, f"keyword arguments are not allowed (in the call of {func.id})")
        if any(isinstance(arg, ast.Starred) for arg in node.args):
            raise formula_error(text, "starred arguments (*args) are not allowed")
        least, most = ARITY[func.id]
        count = len(node.args)
        if count < least or (most is not None and count > most):
            if most is None:
                wanted = f"at least {least} arguments"
            else:
                wanted = f"{least} argument" + ("s" if least != 1 else "")
            raise formula_error(text, f"function '{func.id}' takes {wanted}, got {count}")
    elif not isinstance(node, ast.Expression):
        construct = _CONSTRUCT_NAMES.get(type(node), f"the construct {type(node).__name__}")
        verb = "is" if construct in {"attribute access", "await", "yield"} else "are"
        raise formula_error(text, f"{construct} {verb} not allowed")


def check_whitelist(tree: ast.AST, text: str, allowed_names: Sequence[str]) -> None:
    """Check every node of the tree against the whitelist and the depth limit (iteratively)."""
    stack: list[tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise formula_error(text, f"nesting too deep (more than {MAX_DEPTH} levels)")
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


def syntax_tree(text: str) -> ast.Expression:
    """Check the raw text and parse it with :func:`ast.parse` (which does not evaluate)."""
    if len(text) > MAX_LENGTH:
        raise formula_error(text, f"text too long ({len(text)} characters; at most {MAX_LENGTH})")
    stripped = text.strip()
    if not stripped:
        raise FormulaError(f"empty formula {quote(text)}")
    if _bracket_depth(stripped) > MAX_DEPTH:
        raise formula_error(text, f"nesting too deep (more than {MAX_DEPTH} levels of brackets)")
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
        raise FormulaError(f"syntax error in formula {quote(text)}{where}: {exc.msg}") from None
    except (RecursionError, MemoryError):
        raise formula_error(text, "nesting too deep") from None
    except Exception as exc:  # e.g. null bytes, unencodable characters
        raise FormulaError(f"cannot read formula {quote(text)}: {exc}") from None
    return tree
