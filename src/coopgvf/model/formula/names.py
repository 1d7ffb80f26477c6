"""The names a formula may use: the whitelisted functions and constants, and the variables.

The whitelist maps each name to the sympy object it builds. The mappings are read-only and
lazy: membership tests, iteration and ``len`` never import sympy, only looking up a value does.
"""

from __future__ import annotations

import keyword
from collections.abc import Callable, Iterator, Mapping, Sequence
from types import MappingProxyType
from typing import Any

from coopgvf.errors import FormulaError
from coopgvf.model.formula.lazy import sympy

__all__ = ["ALLOWED_CONSTANTS", "ALLOWED_FUNCTIONS"]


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
ARITY: Mapping[str, tuple[int, int | None]] = MappingProxyType(
    {
        name: {"atan2": (2, 2), "min": (2, None), "max": (2, None)}.get(name, (1, 1))
        for name in ALLOWED_FUNCTIONS
    }
)


def check_variables(variables: Sequence[str] | str) -> tuple[str, ...]:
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


def real_symbols(names: Sequence[str]) -> tuple[sympy.Symbol, ...]:
    return tuple(sympy.Symbol(name, real=True) for name in names)
