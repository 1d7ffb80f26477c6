"""The adaptive methods of :func:`scipy.integrate.solve_ivp` as a solver object,
:class:`Adaptive`, and the loop that steps one of them one step at a time.

It keeps the engine contract of :mod:`coopgvf.engine.solvers.base`; the outputs are
interpolated (dense output) at :func:`~coopgvf.engine.solvers.base.output_times`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.engine.solvers.base import (
    ADAPTIVE_METHODS,
    DEFAULT_ATOL,
    DEFAULT_METHOD,
    DEFAULT_RTOL,
    Counter,
    Run,
    StepHooks,
    check_positive,
    fastest_agent,
    first_bad_agent,
    located,
    method_name,
    output_times,
    stack,
)
from coopgvf.errors import CoopGVFError, SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = ["Adaptive"]


@dataclass(frozen=True)
class Adaptive:
    """An adaptive method of :func:`scipy.integrate.solve_ivp`, stepped one step at a time.

    Parameters
    ----------
    method : str
        One of :data:`ADAPTIVE_METHODS` (any case; stored as scipy spells it).
    rtol, atol : float
        Tolerances (finite, ``> 0``; defaults :data:`DEFAULT_RTOL`, :data:`DEFAULT_ATOL`).
    max_step : float
        Largest step, seconds (``> 0``; no limit by default).

    Raises
    ------
    SimulationError
        Naming the option, the rule and the value.

    Examples
    --------
    >>> Adaptive("rk45", rtol=1e-8)
    Adaptive(method='RK45', rtol=1e-08, atol=1e-12, max_step=inf)
    >>> Adaptive(rtol=0.0)
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.base.SolverOptionError: rtol must be a finite number > 0, got 0.0
    """

    method: str = DEFAULT_METHOD
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    max_step: float = math.inf

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", method_name(self.method, ADAPTIVE_METHODS))
        object.__setattr__(self, "rtol", check_positive("rtol", self.rtol))
        object.__setattr__(self, "atol", check_positive("atol", self.atol))
        object.__setattr__(self, "max_step",
                           check_positive("max_step", self.max_step, " (seconds)", allow_inf=True))

    def default_output_interval(self, t_end: float) -> float:
        """The sampling of the results when none is given: ``t_end / 1500``, at most 0.01 s."""
        return min(0.01, t_end / 1500)

    def check(self, t_end: float, output_interval: float) -> int:
        """Nothing to refuse: any output interval is interpolated (dense output). Returns 1."""
        return 1

    def integrate(
        self,
        system: CooperativeSystem,
        t_end: float,
        output_interval: float,
        *,
        progress: Callable[[float], None] | None = None,
        hooks: StepHooks | None = None,
    ) -> Run:
        """Integrate ``system`` to ``t_end`` (the engine contract of :mod:`.base`)."""
        if hooks is not None:
            raise SimulationError(
                f"method {self.method!r} takes no step hooks (it chooses its own steps); use "
                "RK4(step, engine='numpy')"
            )
        from scipy import integrate

        t_out = output_times(t_end, output_interval)
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            return _run_adaptive(system, t_end, t_out, getattr(integrate, self.method),
                                 self.rtol, self.atol, self.max_step, progress)



def _run_adaptive(system, t_end, t_out, method, rtol, atol, max_step, progress) -> Run:
    fun = Counter(system)
    y0 = system.initial_state()
    ts, ys = [0.0], [y0.copy()]
    status, message = "success", "the run reached t_end"
    k = 1  # next output index
    try:
        solver = method(fun, 0.0, y0, t_end, rtol=rtol, atol=atol, max_step=max_step)
        while solver.status == "running":
            t_old = solver.t
            msg = solver.step()
            if solver.status == "failed":
                status = "failed"
                message = (
                    f"the solver failed at t = {solver.t:.6g} s: {msg} "
                    f"({fastest_agent(system, solver.t, solver.y)})"
                )
                break
            if not np.all(np.isfinite(solver.y)):
                status = "failed"
                message = (
                    f"the state became non-finite at t = {solver.t:.6g} s "
                    f"({first_bad_agent(system, solver.y)})"
                )
                break
            j = k
            while j < len(t_out) and t_out[j] <= solver.t + 1e-12 * max(1.0, t_end):
                j += 1
            if j > k:
                sol = solver.dense_output()
                chunk = np.clip(t_out[k:j], t_old, solver.t)
                values = sol(chunk)
                ts.extend(t_out[k:j].tolist())
                ys.extend(values.T)
                k = j
            if progress is not None:
                progress(solver.t)
    except CoopGVFError as err:
        status, message = "failed", located(err, ts[-1])
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    return Run(*stack(system, ts, ys), status, message, fun.nfev)
