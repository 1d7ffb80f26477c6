"""The ``[field]`` section: the gains of the guiding vector field and ``k_c``."""

from __future__ import annotations

import warnings
from typing import Annotated, Literal

from pydantic import BeforeValidator, field_validator

from coopgvf.scenario.base import Model
from coopgvf.scenario.values import NonNegativeNumber, PositiveNumber, PositiveScalars, not_bool


class FieldSpec(Model):
    """Gains of the guiding vector field and the coordination gain ``k_c``."""

    k: PositiveScalars = 1.0
    g: PositiveNumber = 1.0
    g_x: PositiveScalars = 1.0
    k_c: NonNegativeNumber = 0.0
    direction: Annotated[Literal[1, -1], BeforeValidator(not_bool)] = 1

    @field_validator("g")
    @classmethod
    def _warn_large_g(cls, value: float) -> float:
        if value > 1:
            warnings.warn(
                f"field.g = {value:g} is above the paper's sufficient bound 0 < g <= 1 for "
                "coordination; runs usually still converge",
                UserWarning,
                stacklevel=2,
            )
        return value
