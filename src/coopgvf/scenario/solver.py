"""The ``[solver]`` section: the integration method, its tolerances or step, and the
sampling of the results."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator

from coopgvf.scenario.base import _Model
from coopgvf.scenario.values import PositiveNumber

#: Most output samples (``t_end / output_interval``) a scenario may ask for.
MAX_OUTPUT_SAMPLES = 1_000_000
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
    output_precision: Literal["float64", "float32"] = "float64"
