"""The engines that integrate a :class:`~coopgvf.engine.system.CooperativeSystem`, as solver
objects, one module per solver (as SciPy's ``integrate._ivp`` and diffrax's ``_solver``).

- :mod:`coopgvf.engine.solvers.base`: the numbered engine contract every engine keeps, the
  method names and defaults, the option checks, :class:`Run`, :class:`StepHooks` and the
  diagnostics of a failed step;
- :mod:`coopgvf.engine.solvers.rk4`: :class:`RK4`, fixed-step RK4 (numpy, or the compiled loop
  of :mod:`coopgvf.engine.compiled_rk4` when it can);
- :mod:`coopgvf.engine.solvers.adaptive`: :class:`Adaptive`, the methods of
  :func:`scipy.integrate.solve_ivp`;
- :mod:`coopgvf.engine.solvers.make`: :func:`make_solver`, the solver of a method name.

The public names of all four are importable from here (``coopgvf.engine.solvers.RK4``).
"""

from coopgvf.engine.solvers.adaptive import Adaptive
from coopgvf.engine.solvers.base import (
    ADAPTIVE_METHODS,
    DEFAULT_ATOL,
    DEFAULT_METHOD,
    DEFAULT_RTOL,
    ENGINES,
    METHODS,
    Counter,
    Run,
    SolverOptionError,
    StepHooks,
    check_positive,
    first_bad_agent,
    located,
    method_name,
    output_times,
)
from coopgvf.engine.solvers.make import Solver, make_solver
from coopgvf.engine.solvers.rk4 import NOT_BUILT, RK4, rk4_step

__all__ = [
    "ADAPTIVE_METHODS",
    "DEFAULT_ATOL",
    "DEFAULT_METHOD",
    "DEFAULT_RTOL",
    "ENGINES",
    "METHODS",
    "NOT_BUILT",
    "RK4",
    "Adaptive",
    "Counter",
    "Run",
    "Solver",
    "SolverOptionError",
    "StepHooks",
    "check_positive",
    "first_bad_agent",
    "located",
    "make_solver",
    "method_name",
    "output_times",
    "rk4_step",
]
