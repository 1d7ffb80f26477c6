"""The pieces of error messages: every message quotes the formula it is about."""

from __future__ import annotations

from coopgvf.errors import FormulaError
from coopgvf.model.formula.lazy import sympy


def quote(text: str) -> str:
    r"""Quote a formula text for an error message (very long texts are shortened).

    Characters that would not show as themselves (a newline, a tab, other control and
    format characters) are written as Python escapes, so the message stays one line.

    Examples
    --------
    >>> print(quote("sin(t\n)+x"))
    'sin(t\n)+x'
    """
    if len(text) > 200:
        text = text[:120] + "..." + text[-40:]
    text = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    return f"'{text}'"


def short(expr: sympy.Basic) -> str:
    """A sympy expression as text for a message, shortened if long."""
    try:
        text = str(expr)
    except ValueError:  # integers too long to print
        return "<a very long expression>"
    return text if len(text) <= 80 else text[:60] + "..."


def formula_error(text: str, message: str) -> FormulaError:
    return FormulaError(f"{message} in formula {quote(text)}")
