"""The ``[solver]`` section: the integration method, its tolerances or step, and the
sampling of the results.

It describes a solver object of :mod:`coopgvf.engine.solvers` (:meth:`SolverSpec.build`): the
method list, the defaults and the rules of the options are the solver objects'.
"""

from __future__ import annotations

import warnings
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, model_validator

from coopgvf.base.limits import MAX_OUTPUT_SAMPLES
from coopgvf.engine.solvers import (
    DEFAULT_ATOL,
    DEFAULT_METHOD,
    DEFAULT_RTOL,
    METHODS,
    Solver,
    make_solver,
    method_name,
)
from coopgvf.scenario.base import Model
from coopgvf.scenario.values import PositiveNumber

__all__ = ["MAX_OUTPUT_SAMPLES", "METHODS", "SolverSpec"]


def _method(value: Any) -> Any:
    return method_name(value) if isinstance(value, str) else value


class SolverSpec(Model):
    method: Annotated[Literal[METHODS], BeforeValidator(_method)] = DEFAULT_METHOD
    rtol: PositiveNumber = DEFAULT_RTOL
    atol: PositiveNumber = DEFAULT_ATOL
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

    def build(self) -> Solver:
        """The solver object this section describes (:func:`coopgvf.engine.solvers.make_solver`).

        Raises
        ------
        coopgvf.engine.solvers.SolverOptionError
            When the solver object refuses an option (``rk4`` without a step); its ``option``
            names the key.

        Examples
        --------
        >>> SolverSpec(method="rk4", step=0.01).build()
        RK4(step=0.01, engine='auto')
        >>> SolverSpec().build()
        Adaptive(method='DOP853', rtol=1e-10, atol=1e-12, max_step=inf)
        """
        return make_solver(self.method, rtol=self.rtol, atol=self.atol, step=self.step)
