"""The solver object of a method name: :func:`make_solver`, and :data:`Solver`, what the entry
points take.

:func:`make_solver` is what the ``[solver]`` section of a scenario calls
(:class:`coopgvf.scenario.SolverSpec`); the method names and the defaults are those of
:mod:`coopgvf.engine.solvers.base`.
"""

from __future__ import annotations

import math

from coopgvf.engine.solvers.adaptive import Adaptive
from coopgvf.engine.solvers.base import (
    DEFAULT_ATOL,
    DEFAULT_METHOD,
    DEFAULT_RTOL,
    METHODS,
    EngineName,
    SolverOptionError,
    method_name,
)
from coopgvf.engine.solvers.rk4 import RK4

__all__ = ["Solver", "make_solver"]

Solver = RK4 | Adaptive
"""A solver object: what :func:`coopgvf.engine.simulate.simulate` takes as ``solver``."""


def make_solver(
    method: str = DEFAULT_METHOD,
    *,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    step: float | None = None,
    max_step: float = math.inf,
    engine: EngineName = "auto",
) -> Solver:
    """The solver object of a method name (one of :data:`METHODS`, any case) and options.

    ``rk4`` takes ``step`` (required) and ``engine``; the adaptive methods take ``rtol``,
    ``atol`` and ``max_step``. Options that do not apply to the method are not used (a
    scenario holds all of them; :class:`coopgvf.scenario.SolverSpec` warns about a step with
    an adaptive method).

    Raises
    ------
    SimulationError
        For an unknown method, ``rk4`` without a step, or an option out of range.

    Examples
    --------
    >>> make_solver("rk4", step=0.01)
    RK4(step=0.01, engine='auto')
    >>> make_solver()
    Adaptive(method='DOP853', rtol=1e-10, atol=1e-12, max_step=inf)
    >>> make_solver("rk4")
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.base.SolverOptionError: method 'rk4' needs a step, e.g. step = 0.01
    """
    name = method_name(method, METHODS)
    if name == "rk4":
        if step is None:
            detail = "method 'rk4' needs a step, e.g. step = 0.01"
            raise SolverOptionError("step", detail, detail)
        return RK4(step, engine)
    return Adaptive(name, rtol=rtol, atol=atol, max_step=max_step)
