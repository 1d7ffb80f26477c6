"""The pieces of error messages: every message quotes the formula it is about."""

from __future__ import annotations

from coopgvf.errors import FormulaError
from coopgvf.formula._lazy import sympy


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
