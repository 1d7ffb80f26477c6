"""Classical fixed-step RK4 as a solver object, :class:`RK4`: the numpy loop, and the choice of
the compiled loop of :mod:`coopgvf.engine.compiled_rk4` when the system allows it.

Both loops keep the engine contract of :mod:`coopgvf.engine.solvers.base`; the numpy one is the
readable reference (and the only engine that takes :class:`~coopgvf.engine.solvers.base.StepHooks`),
the compiled one computes the same numbers to round-off.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.solvers.base import (
    ENGINES,
    Counter,
    EngineName,
    Run,
    SolverOptionError,
    StepHooks,
    check_positive,
    first_bad_agent,
    located,
    stack,
)
from coopgvf.errors import CoopGVFError, SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = ["NOT_BUILT", "RK4", "rk4_step"]

NOT_BUILT = (
    "engine 'compiled': the compiled kernel is not built (coopgvf needs a C compiler when it "
    "is installed); reinstall with gcc or clang, or use engine 'numpy'"
)
"""Why ``engine="compiled"`` cannot run on this install."""


def rk4_step(fun, t: float, y: NDArray[np.float64], h: float,
             k1: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """One classical RK4 step of ``y' = fun(t, y)`` (``k1`` may be given when already known).

    Examples
    --------
    >>> float(rk4_step(lambda t, y: y, 0.0, np.array([1.0]), 0.1)[0])  # e^0.1 to 1e-7
    1.1051708333333332
    """
    if k1 is None:
        k1 = fun(t, y)
    k2 = fun(t + 0.5 * h, y + (0.5 * h) * k1)
    k3 = fun(t + 0.5 * h, y + (0.5 * h) * k2)
    k4 = fun(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)



@dataclass(frozen=True)
class RK4:
    """Classical fixed-step RK4.

    Parameters
    ----------
    step : float
        The step, seconds (finite, ``> 0``).
    engine : {"auto", "compiled", "numpy"}
        ``"auto"`` uses the compiled loop of :mod:`coopgvf.engine.compiled_rk4` when the system
        allows it
        (a closed-form path on a rigid frame, ``t_end`` a whole number of steps, the kernel
        built, no hooks) and numpy otherwise; ``"compiled"`` requires it; ``"numpy"`` never
        uses it. Both compute the same numbers (to round-off).

    Raises
    ------
    SimulationError
        Naming the option, the rule and the value.

    Examples
    --------
    >>> RK4(0.01)
    RK4(step=0.01, engine='auto')
    >>> RK4(-1.0)
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.base.SolverOptionError: step must be a finite number > 0 (seconds), \
got -1.0
    >>> RK4(0.01, engine="gpu")
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.base.SolverOptionError: engine must be one of 'auto', 'compiled', \
'numpy', got \
'gpu'
    """

    step: float
    engine: EngineName = "auto"

    def __post_init__(self) -> None:
        object.__setattr__(self, "step", check_positive("step", self.step, " (seconds)"))
        if self.engine not in ENGINES:
            detail = f"must be one of {', '.join(map(repr, ENGINES))}, got {self.engine!r}"
            raise SolverOptionError("engine", detail, f"engine {detail}")

    @property
    def method(self) -> str:
        """``"rk4"``, the name results and ``summary.json`` record."""
        return "rk4"

    def default_output_interval(self, t_end: float) -> float:
        """The sampling of the results when none is given: every step."""
        return self.step

    def check(self, t_end: float, output_interval: float) -> int:
        """Refuse a run this solver cannot make; return the steps per output sample.

        Raises
        ------
        SimulationError
            When the step is larger than the run or ``output_interval`` is not a whole
            multiple of the step (the message names the option, the rule and the values).

        Examples
        --------
        >>> RK4(0.01).check(1.0, 0.1)
        10
        >>> RK4(0.01).check(1.0, 0.015)
        Traceback (most recent call last):
        ...
        coopgvf.engine.solvers.base.SolverOptionError: output_interval = 0.015 s must be a whole \
multiple \
of solver.step = 0.01 s
        """
        if self.step > t_end:
            detail = f"{self.step:g} s is larger than the run (t_end = {t_end:g} s)"
            raise SolverOptionError("step", detail, f"step = {detail}")
        ratio = output_interval / self.step
        every = round(ratio)
        if every < 1 or abs(ratio - every) > 1e-6 * ratio:
            detail = (f"{output_interval:g} s must be a whole multiple of solver.step = "
                      f"{self.step:g} s")
            raise SolverOptionError("output_interval", detail, f"output_interval = {detail}")
        return every

    def compiled_for(self, system: CooperativeSystem, t_end: float,
                     hooks: StepHooks | None = None) -> bool:
        """Whether this run goes through the compiled loop (see ``engine``).

        Raises
        ------
        SimulationError
            For ``engine="compiled"`` when the system, ``t_end``, the hooks or the install
            do not allow it.
        """
        if self.engine == "numpy":
            return False
        if hooks is not None:
            if self.engine == "compiled":
                raise SimulationError(
                    "engine 'compiled' takes no step hooks (the communication loop runs on "
                    "the numpy engine); use engine 'numpy' or 'auto'"
                )
            return False
        from coopgvf.engine.compiled_rk4 import available, supports

        n = t_end / self.step
        whole = abs(n - round(n)) <= 1e-9 * max(1.0, n)
        ok = whole and supports(system)
        if self.engine == "compiled" and not ok:
            raise SimulationError(
                "engine 'compiled' needs a closed-form path on a rigid frame and t_end a whole "
                "number of steps"
            )
        if self.engine == "compiled" and not available():
            raise SimulationError(NOT_BUILT)
        return ok and available()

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
        every = self.check(t_end, output_interval)
        if self.compiled_for(system, t_end, hooks):
            from coopgvf.engine.compiled_rk4 import FastRK4

            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                ((ts, ys, status, message, nfev),) = FastRK4([system]).run(
                    t_end, self.step, every, progress
                )
            return Run(np.asarray(ts), ys, status, message, nfev)
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            return _run_rk4(system, t_end, self.step, every, progress, hooks)



def _run_rk4(system, t_end, step, every, progress, hooks) -> Run:
    rhs = Counter(system, None if hooks is None else hooks.rhs)
    y = system.initial_state()
    ts, ys = [0.0], [y.copy()]
    n_steps = int(np.floor(t_end / step + 1e-9))
    rest = t_end - n_steps * step
    status, message = "success", "the run reached t_end"
    t = 0.0
    h = step
    try:
        for s in range(1, n_steps + (1 if rest > 1e-9 * step else 0) + 1):
            if s > n_steps:
                h = rest
            k1 = None if hooks is None else hooks.before_step(s - 1, t, y, rhs)
            y = rk4_step(rhs, t, y, h, k1)
            t = s * step if s <= n_steps else t_end
            if not np.all(np.isfinite(y)):
                status = "failed"
                message = (
                    f"the state became non-finite at t = {t:.6g} s ({first_bad_agent(system, y)})"
                )
                break
            if s % every == 0 or s > n_steps or s == n_steps:
                ts.append(t)
                ys.append(y)
            if progress is not None:
                progress(t)
    except CoopGVFError as err:
        status, message = "failed", located(err, t)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    return Run(*stack(system, ts, ys), status, message, rhs.nfev)
