"""The size limits of formula texts and of the numbers they build.

They are checked before sympy computes anything expensive (:mod:`coopgvf.model.formula.syntax`
for the text, :mod:`coopgvf.model.formula.build` for the numbers), so that inputs such as
``9**9**9`` are refused at once instead of hanging.
"""

from __future__ import annotations

__all__ = ["MAX_DEPTH", "MAX_EXPONENT", "MAX_INT_DIGITS", "MAX_LENGTH", "MAX_LOG10"]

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
MAX_NUMBER_LOG10 = 400
