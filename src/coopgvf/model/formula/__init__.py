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

# The sub-modules, one concept each; everything public is re-exported here (private names
# stay in their modules), and
# ``coopgvf.model.formula`` stays the one import path (docs/api.md documents this package):
#   _lazy       the lazy proxies of sympy and mpmath (imported on first use)
#   limits      MAX_LENGTH, MAX_DEPTH and the other size limits
#   names       ALLOWED_FUNCTIONS, ALLOWED_CONSTANTS and the checks of variable names
#   messages    the quoting of formulas in error messages
#   syntax      reading the text: ast.parse and the whitelist checks of the syntax tree
#   sizes       cheap size estimates of sympy numbers
#   build       the sympy builder, with its size checks, and parse
#   numeric     the sympy-free numeric evaluator of simple formulas
#   evaluation  numeric forms, lambdify's input and exact constant values
#   core        the Formula class and constant

from __future__ import annotations

from coopgvf.model.formula.build import parse
from coopgvf.model.formula.core import Formula, constant
from coopgvf.model.formula.limits import (
    MAX_DEPTH,
    MAX_EXPONENT,
    MAX_INT_DIGITS,
    MAX_LENGTH,
    MAX_LOG10,
)
from coopgvf.model.formula.names import ALLOWED_CONSTANTS, ALLOWED_FUNCTIONS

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
