"""The ``[solver]`` section: the integration method, its tolerances or step, and the
sampling of the results."""

from __future__ import annotations

import warnings
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, model_validator

from coopgvf.limits import MAX_OUTPUT_SAMPLES
from coopgvf.scenario.base import _Model
from coopgvf.scenario.values import PositiveNumber

__all__ = ["MAX_OUTPUT_SAMPLES", "METHODS", "SolverSpec"]

#: Integration methods: the adaptive methods of ``scipy.integrate.solve_ivp`` and ``rk4``.
METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "rk4")


def _method(value: Any) -> Any:
    if isinstance(value, str):
        for name in METHODS:
            if value.lower() == name.lower():
                return name
        raise ValueError(f"unknown method {value!r}; use one of {', '.join(METHODS)}")
    return value


class SolverSpec(_Model):
    method: Annotated[
        Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA", "rk4"],
        BeforeValidator(_method),
    ] = "DOP853"
    rtol: PositiveNumber = 1e-10
    atol: PositiveNumber = 1e-12
    step: PositiveNumber | None = None
    output_interval: PositiveNumber | None = None
    time_limit: PositiveNumber | None = None
    output_precision: Literal["float64", "float32"] = "float64"

    @model_validator(mode="after")
    def _warn_ignored_step(self) -> SolverSpec:
        # a warning, not a refusal: the scenario.toml of earlier runs may hold both
        if self.step is not None and self.method != "rk4":
            warnings.warn(
                f"solver.step = {self.step:g} s is ignored: method {self.method!r} chooses its "
                "own steps (set solver.method = \"rk4\" for fixed steps, or remove "
                "solver.step)",
                UserWarning,
                stacklevel=2,
            )
        return self
