"""The field types of the scenario models: numbers, formulas and their validators.

Numbers may be numbers or constant formula strings (``"pi/4"``, evaluated with
:func:`coopgvf.model.formula.constant`, never ``eval``); functions of time or of ``theta`` stay as
given (numbers or formula strings, parsed once here to refuse bad text early); non-finite
numbers and non-positive gains are refused. ``docs/gen_pages.py`` names these annotated
types in the scenario reference (through :mod:`coopgvf.scenario.models`).
"""

from __future__ import annotations

import math
import numbers
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BeforeValidator, Field

from coopgvf.model.formula import Formula, constant
from coopgvf.scenario.base import show_value


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _type_name(value: Any) -> str:
    return {str: "a string", bool: "a boolean", list: "a list", dict: "a table"}.get(
        type(value), type(value).__name__
    )


def _show_number(value: Any) -> str:
    """A number for a message; an integer too long to show is described by its size."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**30:
        digits = len(str(abs(value))) if abs(value).bit_length() < 14_000 else None
        size = f"{digits} digits" if digits is not None else f"{abs(value).bit_length()} bits"
        return f"an integer of {size} (about {'-' if value < 0 else ''}10**{_log10(value)})"
    return show_value(value)


def _log10(value: int) -> int:
    return int(abs(value).bit_length() * math.log10(2))


def finite_float(value: Any) -> float:
    """``value`` (an int or a float) as a finite float, or a ValueError saying why not.

    The one check every number of a scenario or a sweep goes through: NaN, infinities and
    integers beyond the float range (TOML integers are unbounded) are refused.

    Examples
    --------
    >>> finite_float(3)
    3.0
    >>> finite_float(10**400)
    Traceback (most recent call last):
    ...
    ValueError: must be a finite number within the float range (up to 1.8e+308), got an \
integer of 401 digits (about 10**400)
    """
    try:
        result = float(value)
    except OverflowError:
        result = math.inf
    if not math.isfinite(result):
        raise ValueError(
            f"must be a finite number within the float range (up to 1.8e+308), got "
            f"{_show_number(value)}"
            if isinstance(value, int)
            else f"must be a finite number, got {show_value(value)}"
        )
    return result


def as_number(value: Any) -> float:
    """A finite number from a number or a constant formula string."""
    if isinstance(value, str):
        return constant(value)
    if not _is_number(value):
        raise ValueError(f"expected a number or a formula string, got {_type_name(value)}")
    return finite_float(value)


def _number_or_list(value: Any) -> float | list[float]:
    if isinstance(value, list):
        out = []
        for k, item in enumerate(value):
            try:
                out.append(as_number(item))
            except ValueError as err:
                raise ValueError(f"entry {k}: {err}") from None
        return out
    return as_number(value)


def _formula_in(variables: tuple[str, ...]):
    def check(value: Any) -> float | str:
        if isinstance(value, str):
            Formula(value, variables)  # refuses bad or unsafe text; the text is kept as given
            return value
        return as_number(value)

    return check


def _positive(value: float | list[float]) -> float | list[float]:
    values = value if isinstance(value, list) else [value]
    if not all(v > 0 for v in values):
        raise ValueError(f"must be positive (> 0), got {show_value(value)}")
    return value


def _non_negative(value: float) -> float:
    if not value >= 0:
        raise ValueError(f"must be >= 0, got {show_value(value)}")
    return value


def as_pair(value: list[int]) -> list[int]:
    """``value`` if it is two agent numbers ``[i, j]`` (an edge), else a ValueError."""
    if len(value) != 2:
        raise ValueError(f"must be two agent numbers [i, j], got {show_value(value)}")
    return value


def not_bool(value: Any) -> Any:
    """``value`` unless it is a boolean (TOML's ``true`` is not the number 1 here)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got a boolean ({str(value).lower()})")
    return value


Number = Annotated[float, BeforeValidator(as_number)]
PositiveNumber = Annotated[float, BeforeValidator(as_number), AfterValidator(_positive)]
NonNegativeNumber = Annotated[float, BeforeValidator(as_number), AfterValidator(_non_negative)]
Vector = list[Number]
Scalars = Annotated[float | list[float], BeforeValidator(_number_or_list)]
PositiveScalars = Annotated[
    float | list[float], BeforeValidator(_number_or_list), AfterValidator(_positive)
]
TimeValue = Annotated[float | str, BeforeValidator(_formula_in(("t",)))]
ThetaFormula = Annotated[float | str, BeforeValidator(_formula_in(("theta",)))]
StrictInt = Annotated[int, Field(strict=True)]


def _formula_text(value: Any) -> float | str:
    """Formula text whose variables are only known at build time (checked then)."""
    if isinstance(value, str):
        return value
    return as_number(value)


FormulaText = Annotated[float | str, BeforeValidator(_formula_text)]
