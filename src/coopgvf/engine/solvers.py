"""The engines that integrate a :class:`~coopgvf.engine.system.CooperativeSystem`, as solver
objects.

A solver object names an engine and holds its options, checked when it is made (in the
spirit of diffrax's solvers): a bad option is refused at once, naming the option, the rule
and the value received.

- :class:`RK4` ``(step, engine="auto")``: classical fixed-step RK4, on the compiled loop of
  :mod:`coopgvf.engine.compiled_rk4` when the system allows it (``engine="auto"``), always
  (``"compiled"``) or never (``"numpy"``, the readable reference; both compute the same
  numbers to round-off).
- :class:`Adaptive` ``(method="DOP853", rtol=1e-10, atol=1e-12, max_step=inf)``: an adaptive
  method of :func:`scipy.integrate.solve_ivp`, one of :data:`ADAPTIVE_METHODS`.

:func:`make_solver` builds either from a method name (one of :data:`METHODS`) and options, as
the ``[solver]`` section of a scenario does (:class:`coopgvf.scenario.SolverSpec`). The
defaults and the method list are defined here only.

:func:`coopgvf.engine.simulate.simulate` checks the run, calls the solver's :meth:`~RK4.integrate`
and builds the result from what it returns (:func:`coopgvf.engine.assemble.build_result`).

**The engine contract.** Every engine (numpy RK4, compiled RK4, adaptive) satisfies these
points; the tests check each of them for each engine (``tests/test_solvers.py``).
``solver.integrate(system, t_end, output_interval, *, progress=None, hooks=None)``:

1. **Receives** a system (a :class:`~coopgvf.engine.system.CooperativeSystem` or subclass; the
   engine reads ``initial_state()``, ``rhs(t, y)``, ``split(y)`` and ``state_size``), the
   final time ``t_end`` (finite, ``> 0``) and the output interval (finite, ``> 0``; for RK4 a
   whole multiple of the step, see :meth:`RK4.check`). The output times are
   :func:`output_times` ``(t_end, output_interval)``: ``0, dt, 2 dt, ...`` and ``t_end``.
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

The engines never build the result: that, and the sizes refused before a run
(:func:`coopgvf.engine.simulate.check_run_size`), are :func:`coopgvf.engine.simulate.simulate`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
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

ADAPTIVE_METHODS: tuple[str, ...] = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
"""The adaptive methods of :func:`scipy.integrate.solve_ivp` (:class:`Adaptive`; scipy is
imported only when one runs: it costs start-up time that RK4 runs do not need)."""

METHODS: tuple[str, ...] = (*ADAPTIVE_METHODS, "rk4")
"""Every method name :func:`make_solver` accepts (``[solver] method`` of a scenario)."""

DEFAULT_METHOD = "DOP853"
"""The method of :class:`Adaptive` and of :func:`coopgvf.engine.simulate.simulate` by default."""

DEFAULT_RTOL = 1e-10
"""Relative tolerance of :class:`Adaptive` by default (with :data:`DEFAULT_ATOL`, path errors
of 1e-6 and agreement with an independent implementation to better than 1e-6 on the paper's
cases)."""

DEFAULT_ATOL = 1e-12
"""Absolute tolerance of :class:`Adaptive` by default."""

ENGINES: tuple[str, ...] = ("auto", "compiled", "numpy")
"""The engines of :class:`RK4`."""

EngineName = Literal["auto", "compiled", "numpy"]

NOT_BUILT = (
    "engine 'compiled': the compiled kernel is not built (coopgvf needs a C compiler when it "
    "is installed); reinstall with gcc or clang, or use engine 'numpy'"
)
"""Why ``engine="compiled"`` cannot run on this install."""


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
    coopgvf.engine.solvers.SolverOptionError: step must be a finite number > 0 (seconds), got nan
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
    coopgvf.engine.solvers.SolverOptionError: step must be a finite number > 0 (seconds), got -1.0
    >>> RK4(0.01, engine="gpu")
    Traceback (most recent call last):
    ...
    coopgvf.engine.solvers.SolverOptionError: engine must be one of 'auto', 'compiled', \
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
        coopgvf.engine.solvers.SolverOptionError: output_interval = 0.015 s must be a whole \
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
        """Integrate ``system`` to ``t_end`` (the engine contract, in the module docstring)."""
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
    coopgvf.engine.solvers.SolverOptionError: rtol must be a finite number > 0, got 0.0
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
        """Integrate ``system`` to ``t_end`` (the engine contract, in the module docstring)."""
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


Solver = RK4 | Adaptive
"""A solver object: what :func:`coopgvf.engine.simulate.simulate` takes as ``solver``."""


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
    coopgvf.engine.solvers.SolverOptionError: method 'rk4' needs a step, e.g. step = 0.01
    """
    name = method_name(method, METHODS)
    if name == "rk4":
        if step is None:
            detail = "method 'rk4' needs a step, e.g. step = 0.01"
            raise SolverOptionError("step", detail, detail)
        return RK4(step, engine)
    return Adaptive(name, rtol=rtol, atol=atol, max_step=max_step)


# ----------------------------------------------------------------------------------------
# the numpy engines
# ----------------------------------------------------------------------------------------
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


def _fastest_agent(system: CooperativeSystem, t: float, y: NDArray[np.float64]) -> str:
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


def _stack(system: CooperativeSystem, ts: list, ys: list) -> tuple[NDArray, NDArray]:
    return np.asarray(ts), np.asarray(ys).reshape(len(ts), system.state_size)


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
                    f"({_fastest_agent(system, solver.t, solver.y)})"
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
    return Run(*_stack(system, ts, ys), status, message, fun.nfev)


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
    return Run(*_stack(system, ts, ys), status, message, rhs.nfev)
