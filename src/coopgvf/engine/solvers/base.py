"""The engine contract, and what every engine shares: the method names and defaults, the
option checks, the output times, what an engine returns, its hooks and its diagnostics.

The engines that integrate a :class:`~coopgvf.engine.system.CooperativeSystem` are solver
objects: a solver object names an engine and holds its options, checked when it is made (in
the spirit of diffrax's solvers): a bad option is refused at once, naming the option, the rule
and the value received. One module per solver, as in SciPy's ``integrate._ivp``:

- :class:`~coopgvf.engine.solvers.RK4` ``(step, engine="auto")``
  (:mod:`coopgvf.engine.solvers.rk4`): classical fixed-step RK4, on the compiled loop of
  :mod:`coopgvf.engine.compiled_rk4` when the system allows it (``engine="auto"``), always
  (``"compiled"``) or never (``"numpy"``, the readable reference; both compute the same
  numbers to round-off).
- :class:`~coopgvf.engine.solvers.Adaptive` ``(method="DOP853", rtol=1e-10, atol=1e-12,
  max_step=inf)`` (:mod:`coopgvf.engine.solvers.adaptive`): an adaptive method of
  :func:`scipy.integrate.solve_ivp`, one of :data:`ADAPTIVE_METHODS`.

:func:`~coopgvf.engine.solvers.make_solver` (:mod:`coopgvf.engine.solvers.make`) builds either
from a method name (one of :data:`METHODS`) and options, as the ``[solver]`` section of a
scenario does (:class:`coopgvf.scenario.SolverSpec`). The defaults and the method list are
defined here only.

:func:`coopgvf.engine.simulate.simulate` checks the run, calls the solver's
:meth:`~coopgvf.engine.solvers.RK4.integrate` and builds the result from what it returns
(:func:`coopgvf.engine.assemble.build_result`).

**The engine contract.** Every engine (numpy RK4, compiled RK4, adaptive) satisfies these
points; the tests check each of them for each engine (``tests/test_solvers.py``).
``solver.integrate(system, t_end, output_interval, *, progress=None, hooks=None)``:

1. **Receives** a system (a :class:`~coopgvf.engine.system.CooperativeSystem` or subclass; the
   engine reads ``initial_state()``, ``rhs(t, y)``, ``split(y)`` and ``state_size``), the
   final time ``t_end`` (finite, ``> 0``) and the output interval (finite, ``> 0``; for RK4 a
   whole multiple of the step, see :meth:`~coopgvf.engine.solvers.RK4.check`). The output
   times are :func:`output_times` ``(t_end, output_interval)``: ``0, dt, 2 dt, ...`` and
   ``t_end``.
2. **Returns** a :class:`Run` ``(t, y, status, message, nfev)``: ``t (n,)`` the first ``n``
   output times (to round-off: fixed-step engines store ``s * step``), ``y (n, state_size)``
   the states there, ``y[0] = system.initial_state()``. It never returns an empty run.
3. **Success**: ``status == "success"`` and ``message == "the run reached t_end"`` exactly
   when every output time was reached (``n == len(output_times(...))``, ``t[-1] == t_end``).
4. **Blow-up**: a state or a rate that stops being finite ends the run, without raising:
   ``status == "failed"``, the message gives the time (``"t = ... s"``) and names who went
   first, ``"agent k"`` (numbered from 1) or ``"the target"`` (in a batch, possibly
   ``"another run of the batch"``); ``y`` holds every sample before, all finite.
5. **Library errors** (:class:`~coopgvf.errors.CoopGVFError`) raised during the run by the
   user's formulas, the kinematics (pitch at ``+-pi/2``), the transformation or ``progress``
   end it the same way: ``status == "failed"``, the error's message, with the time added when
   it does not say it. The time limit is such an error
   (:class:`~coopgvf.engine.simulate.TimeLimitExceeded`, raised by the ``progress`` that
   :func:`~coopgvf.engine.simulate.with_time_limit` wraps).
6. **Interruption**: ``KeyboardInterrupt`` (Ctrl-C) ends the run, without raising:
   ``status == "interrupted"``, message ``"interrupted by the user at t = ... s"`` (the last
   stored sample).
7. **Progress**: ``progress(t)`` is called with the simulated time, non-decreasing, after
   every accepted step (the compiled engine: after every call into C, which returns at least
   at every output sample and every ~0.1 s of work), the last call at the last stored time.
8. **Hooks at step boundaries** (:class:`StepHooks`; the communication loop of
   :mod:`coopgvf.engine.communication` is built on them): the right-hand side integrated is
   ``hooks.rhs`` instead of ``system.rhs``, and before each step ``s`` (from 0) starting at
   time ``t`` in state ``y`` the engine calls ``hooks.before_step(s, t, y, rhs)``, where
   ``rhs`` is the counted right-hand side, and uses what it returns as the step's first
   stage (``None``: evaluated as usual). Only the numpy RK4 engine takes hooks; the compiled
   and adaptive engines refuse them (:class:`~coopgvf.errors.SimulationError`), and
   ``engine="auto"`` runs on numpy when hooks are given.
9. **Counts**: ``nfev`` is the number of right-hand-side evaluations (those of the hooks
   through the ``rhs`` they are handed included; the compiled engine: 4 per step).
10. **Refusals before running** raise :class:`~coopgvf.errors.SimulationError` naming the
    option, the rule and the value (a step larger than the run, an output interval that is
    not a whole number of steps, hooks an engine cannot take); nothing runs then.

The engines never build the result: that is :func:`coopgvf.engine.simulate.simulate`'s, and
the sizes refused before a run are :func:`coopgvf.engine.checks.check_run_size`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError, SimulationError, TransformError

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = [
    "ADAPTIVE_METHODS",
    "DEFAULT_ATOL",
    "DEFAULT_METHOD",
    "DEFAULT_RTOL",
    "ENGINES",
    "METHODS",
    "Counter",
    "EngineName",
    "Run",
    "SolverOptionError",
    "StepHooks",
    "check_positive",
    "fastest_agent",
    "first_bad_agent",
    "located",
    "method_name",
    "output_times",
    "stack",
]

ADAPTIVE_METHODS: tuple[str, ...] = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
"""The adaptive methods of :func:`scipy.integrate.solve_ivp`
(:class:`~coopgvf.engine.solvers.Adaptive`; scipy is imported only when one runs: it costs
start-up time that RK4 runs do not need)."""

METHODS: tuple[str, ...] = (*ADAPTIVE_METHODS, "rk4")
"""Every method name :func:`~coopgvf.engine.solvers.make_solver` accepts (``[solver] method``
of a scenario)."""

DEFAULT_METHOD = "DOP853"
"""The method of :class:`~coopgvf.engine.solvers.Adaptive` and of
:func:`coopgvf.engine.simulate.simulate` by default."""

DEFAULT_RTOL = 1e-10
"""Relative tolerance of :class:`~coopgvf.engine.solvers.Adaptive` by default (with
:data:`DEFAULT_ATOL`, path errors of 1e-6 and agreement with an independent implementation to
better than 1e-6 on the paper's cases)."""

DEFAULT_ATOL = 1e-12
"""Absolute tolerance of :class:`~coopgvf.engine.solvers.Adaptive` by default."""

ENGINES: tuple[str, ...] = ("auto", "compiled", "numpy")
"""The engines of :class:`~coopgvf.engine.solvers.RK4`."""

EngineName = Literal["auto", "compiled", "numpy"]


class SolverOptionError(SimulationError):
    """A solver option refused: ``option`` names it (``"step"``), ``detail`` gives the rule and
    the value without the option's name, so that a scenario can say ``solver.step: ...``.

    Examples
    --------
    >>> err = SolverOptionError("step", "must be > 0, got -1", "step must be > 0, got -1")
    >>> str(err), err.option, err.detail
    ('step must be > 0, got -1', 'step', 'must be > 0, got -1')
    """

    def __init__(self, option: str, detail: str, message: str | None = None):
        super().__init__(message if message is not None else f"{option}: {detail}")
        self.option = option
        self.detail = detail


def check_positive(option: str, value: Any, unit: str = "", *, allow_inf: bool = False
                   ) -> float:
    """``value`` as a float > 0 (finite unless ``allow_inf``), else a SimulationError that
    names the option, the rule and the value.

    Examples
    --------
    >>> check_positive("step", 0.5)
    0.5
    >>> check_positive("step", float("nan"), " (seconds)")
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.base.SolverOptionError: step must be a finite number > 0 (seconds), \
got nan
    """
    rule = "a number > 0" if allow_inf else "a finite number > 0"
    detail = f"must be {rule}{unit}, got {value!r}"
    number = math.nan
    if not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating):
        number = float(value)
    if math.isnan(number) or number <= 0 or (math.isinf(number) and not allow_inf):
        raise SolverOptionError(option, detail, f"{option} {detail}")
    return number


def output_times(t_end: float, interval: float) -> NDArray[np.float64]:
    """The output times of a run: ``0, interval, 2 interval, ...`` and ``t_end``.

    Examples
    --------
    >>> output_times(1.0, 0.25).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> output_times(1.0, 0.4).tolist()
    [0.0, 0.4, 0.8, 1.0]
    """
    n = int(np.floor(t_end / interval + 1e-9))
    times = np.arange(n + 1) * interval
    if t_end - times[-1] > 1e-9 * max(1.0, t_end):
        times = np.append(times, t_end)
    else:
        times[-1] = t_end if abs(times[-1] - t_end) <= 1e-9 * max(1.0, t_end) else times[-1]
    return times


class Run(NamedTuple):
    """What an engine returns (contract point 2): the stored samples and how the run ended."""

    t: NDArray[np.float64]
    """``(n,)``: the output times reached."""
    y: NDArray[np.float64]
    """``(n, state_size)``: the states there."""
    status: str
    """``"success"``, ``"failed"`` or ``"interrupted"``."""
    message: str
    """Why it ended, with the time."""
    nfev: int
    """Right-hand-side evaluations."""


class StepHooks(Protocol):
    """Hooks at the step boundaries of the numpy RK4 engine (contract point 8)."""

    def rhs(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """The right-hand side to integrate instead of ``system.rhs``."""
        ...

    def before_step(self, s: int, t: float, y: NDArray[np.float64],
                    rhs: Callable[[float, NDArray[np.float64]], NDArray[np.float64]]
                    ) -> NDArray[np.float64] | None:
        """Called before step ``s`` (from 0) at time ``t`` in state ``y``; returns the step's
        first stage ``rhs(t, y)`` when it evaluated it (else None). ``rhs`` is counted."""
        ...




def method_name(method: Any, names: tuple[str, ...] = METHODS) -> str:
    """``method`` spelled as in ``names`` (matched ignoring case), else a
    :class:`SolverOptionError`.

    Examples
    --------
    >>> method_name("dop853")
    'DOP853'
    """
    if isinstance(method, str):
        for name in names:
            if method.lower() == name.lower():
                return name
    detail = f"unknown method {method!r}; use one of {', '.join(names)}"
    raise SolverOptionError("method", detail, detail)



def located(err: CoopGVFError, t: float) -> str:
    """The error's message, with the time and the target named when it does not say them
    (contract point 5).

    Examples
    --------
    >>> located(CoopGVFError("bad"), 2.5)
    'after t = 2.5 s: bad'
    """
    text = str(err)
    if "t = " not in text:
        who = " (the target)" if isinstance(err, TransformError) else ""
        text = f"after t = {t:.6g} s{who}: {text}"
    return text


class Counter:
    """A right-hand side (``system.rhs`` or the hooks') that counts its evaluations and
    refuses a rate that is not finite, naming who (contract points 4 and 9)."""

    def __init__(self, system: CooperativeSystem, rhs: Callable | None = None):
        self.system = system
        self.rhs = system.rhs if rhs is None else rhs
        self.nfev = 0

    def __call__(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        self.nfev += 1
        dy = self.rhs(t, y)
        if not np.all(np.isfinite(dy)):
            raise SimulationError(
                f"the right-hand side became non-finite at t = {t:.6g} s "
                f"({first_bad_agent(self.system, dy, rate=True)})"
            )
        return dy


def fastest_agent(system: CooperativeSystem, t: float, y: NDArray[np.float64]) -> str:
    """Name the agent whose state changes fastest (where a stiff or diverging run fails)."""
    with np.errstate(all="ignore"):
        try:
            dy = system.rhs(t, y)
        except CoopGVFError:
            return "the right-hand side cannot be evaluated there"
    dzeta, dx, dth = system.split(dy)
    if _target_rate_too_large(dzeta):
        return "fastest-changing: the target, whose state or rate is beyond the float range"
    rate = np.nan_to_num(np.abs(dx).sum(axis=-1) + np.abs(dth), nan=np.inf)
    return f"fastest-changing: agent {int(np.argmax(rate)) + 1}"


def _target_rate_too_large(zetadot: NDArray[np.float64]) -> bool:
    """Whether the target's rate is itself beyond the float range (its norm overflows), so
    that whatever it drives (every agent's feed-forward) cannot be finite either."""
    with np.errstate(over="ignore", invalid="ignore"):
        return not np.isfinite(np.linalg.norm(zetadot))


def first_bad_agent(system: CooperativeSystem, y: NDArray[np.float64], rate: bool = False
                    ) -> str:
    """Who made a state (or, with ``rate``, a rate) ``y`` non-finite: the target first, as it
    drives all (contract point 4)."""
    zeta, x, theta = system.split(y)
    if not np.all(np.isfinite(zeta)):
        return "the target's rate" if rate else "the target's state"
    if _target_rate_too_large(zeta):
        return "the target, whose state or rate is beyond the float range"
    bad = ~(np.all(np.isfinite(x), axis=-1) & np.isfinite(theta))
    return f"agent {int(np.argmax(bad)) + 1}"


def stack(system: CooperativeSystem, ts: list, ys: list) -> tuple[NDArray, NDArray]:
    """The stored samples as arrays: ``t (n,)`` and ``y (n, state_size)`` (contract point 2)."""
    return np.asarray(ts), np.asarray(ys).reshape(len(ts), system.state_size)
