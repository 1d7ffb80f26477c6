"""Integrate a cooperative moving-path-following problem: the entry points.

:func:`simulate` integrates one :class:`~coopgvf.engine.system.CooperativeSystem` with a solver
object (:class:`~coopgvf.engine.solvers.RK4`, :class:`~coopgvf.engine.solvers.Adaptive`; the
engines are in :mod:`coopgvf.engine.solvers`, their contract in
:mod:`coopgvf.engine.solvers.base`) and returns one
:class:`~coopgvf.engine.result.SimulationResult`; :func:`simulate_batch` integrates many systems
that share an RK4 step together. Both check the run first
(:func:`coopgvf.engine.checks.check_run_size`) and build
the result from the engine's samples (:func:`coopgvf.engine.assemble.build_result`).

``CooperativeSystem`` and ``rk4_step`` are importable from here too (their homes are
:mod:`coopgvf.engine.system` and :mod:`coopgvf.engine.solvers.rk4`).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence

import numpy as np

from coopgvf.engine.assemble import build_result, build_results
from coopgvf.engine.checks import check_run_size
from coopgvf.engine.result import SimulationResult
from coopgvf.engine.solvers import (
    NOT_BUILT,
    RK4,
    Adaptive,
    Solver,
    check_positive,
    make_solver,
    rk4_step,
)
from coopgvf.engine.system import CooperativeSystem
from coopgvf.errors import SimulationError

__all__ = [
    "CooperativeSystem",
    "TimeLimitExceeded",
    "rk4_step",
    "simulate",
    "simulate_batch",
    "with_time_limit",
]


class TimeLimitExceeded(SimulationError):
    """A run went on past its wall-clock time limit (it stops there, marked failed)."""


def with_time_limit(
    progress: Callable[[float], None] | None, limit: float | None, start: float | None = None
) -> Callable[[float], None] | None:
    """A progress callback that also stops the run ``limit`` seconds (wall clock) after
    ``start`` (default: now), by raising :class:`TimeLimitExceeded`.

    The integration loops of :func:`simulate` (and of the sampled communication) catch it
    like any library error: the run ends ``failed``, with every sample computed so far.
    ``limit=None`` returns ``progress`` unchanged.

    Examples
    --------
    >>> check = with_time_limit(None, 1e-9, start=0.0)
    >>> check(2.5)
    Traceback (most recent call last):
    ...
    coopgvf.engine.simulate.TimeLimitExceeded: over the time limit of 1e-09 s (wall clock), \
at t = 2.5 s
    """
    if limit is None:
        return progress
    limit = float(limit)
    if not np.isfinite(limit) or limit <= 0:
        raise SimulationError(f"time_limit must be a finite number > 0 seconds, got {limit!r}")
    end = (_time.perf_counter() if start is None else start) + limit

    def check(t: float) -> None:
        if progress is not None:
            progress(t)
        if _time.perf_counter() > end:
            raise TimeLimitExceeded(
                f"over the time limit of {limit:g} s (wall clock), at t = {t:.6g} s"
            )

    return check


def _solver_of(solver: Solver | None, legacy: dict) -> Solver:
    """The solver of a call: ``solver``, or one built from the option keywords (calls written
    before solver objects), or :class:`~coopgvf.engine.solvers.Adaptive` by default."""
    given = {k: v for k, v in legacy.items() if v is not None}
    if given:
        if solver is not None:
            raise SimulationError(
                f"give the solver either as solver= or as options, not both; got solver = "
                f"{solver!r} and {', '.join(sorted(given))}"
            )
        return make_solver(**given)
    if solver is None:
        return Adaptive()
    if not isinstance(solver, RK4 | Adaptive):
        raise SimulationError(
            f"solver must be an RK4 or Adaptive object (coopgvf.engine.solvers), got "
            f"{type(solver).__name__}"
        )
    return solver


def simulate(
    system: CooperativeSystem,
    t_end: float,
    solver: Solver | None = None,
    *,
    output_interval: float | None = None,
    progress: Callable[[float], None] | None = None,
    name: str = "",
    time_limit: float | None = None,
    method: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    step: float | None = None,
    max_step: float | None = None,
    engine: str | None = None,
) -> SimulationResult:
    """Integrate ``system`` from ``t = 0`` to ``t_end`` and return one result object.

    Parameters
    ----------
    system : CooperativeSystem
        The problem.
    t_end : float
        Final time, seconds (``> 0``).
    solver : RK4 or Adaptive, optional
        The engine and its options (:mod:`coopgvf.engine.solvers`): ``RK4(step, engine="auto")``
        or ``Adaptive(method, rtol=..., atol=..., max_step=...)``; by default
        ``Adaptive()``, DOP853 with ``rtol = 1e-10``, ``atol = 1e-12``.
    output_interval : float, optional
        Sampling interval of the stored results (default: the step for RK4, where it must
        be a whole multiple of the step; ``t_end / 1500`` capped at 0.01 s for adaptive
        methods).
    progress : callable, optional
        Called with the current simulated time after every accepted step.
    name : str
        Label stored in the result.
    time_limit : float, optional
        Seconds (wall clock) after which the run stops, marked ``"failed"`` with the samples
        computed so far (:func:`with_time_limit`). No limit by default.

    Other Parameters
    ----------------
    method, rtol, atol, step, max_step, engine
        The solver as options instead of an object (the call style from before solver
        objects): ``simulate(sys_, 10.0, method="rk4", step=0.01)`` is
        ``simulate(sys_, 10.0, RK4(0.01))`` (:func:`coopgvf.engine.solvers.make_solver`). Not
        together with ``solver``.

    Raises
    ------
    SimulationError
        For bad arguments, and for a run too large for :data:`coopgvf.base.limits.MEMORY_BUDGET`
        (:func:`coopgvf.engine.checks.check_run_size`).

    Returns
    -------
    SimulationResult
        ``status`` is ``"success"``, ``"failed"`` (the message says why and when; the result
        holds every sample computed before) or ``"interrupted"`` (Ctrl-C).

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import Circle, GuidingField, Static
    >>> from coopgvf.engine.solvers import RK4
    >>> sys_ = CooperativeSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
    ...                          positions=[[3.0, 0.0]], thetas=[0.0])
    >>> res = simulate(sys_, 10.0)
    >>> res.success, bool(res.path_error[-1, 0] < 1e-4)
    (True, True)
    >>> fixed = simulate(sys_, 10.0, RK4(0.01), output_interval=0.1)
    >>> fixed.method, fixed.t.shape, bool(fixed.path_error[-1, 0] < 1e-4)
    ('rk4', (101,), True)
    """
    solver = _solver_of(solver, {"method": method, "rtol": rtol, "atol": atol, "step": step,
                                 "max_step": max_step, "engine": engine})
    t_end = _t_end(t_end)
    if output_interval is None:
        output_interval = solver.default_output_interval(t_end)
    output_interval = check_positive("output_interval", output_interval, " (seconds)")
    solver.check(t_end, output_interval)
    check_run_size(system, t_end, solver, output_interval=output_interval)
    progress = with_time_limit(progress, time_limit)
    start = _time.perf_counter()
    run = solver.integrate(system, t_end, output_interval, progress=progress)
    return build_result(
        system, run.t, run.y, status=run.status, message=run.message, nfev=run.nfev,
        wall_time=_time.perf_counter() - start, method=solver.method, name=name,
    )


def _t_end(t_end: float) -> float:
    t = float(t_end)
    if not np.isfinite(t) or t <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    return t


def simulate_batch(
    systems: Sequence[CooperativeSystem],
    t_end: float,
    solver: RK4,
    *,
    output_interval: float | None = None,
    progress: Callable[[float], None] | None = None,
    names: Sequence[str] | None = None,
) -> list[SimulationResult]:
    """Integrate many systems together with fixed-step RK4, as one vectorised system.

    Runs that share the step (a parameter study, random starts) cost far less together than
    one by one: the agents of every run go through one compiled loop, and runs with the same
    target share its kinematics. Each result equals :func:`simulate` of that system with the
    same solver (to round-off).

    Parameters
    ----------
    systems : sequence of CooperativeSystem
        All of one dimension, each with a closed-form path on a rigid frame.
    t_end : float
        Final time, seconds; a whole number of steps.
    solver : RK4
        The step the runs share. ``engine="auto"`` (default) runs the batch on the compiled
        loop when the kernel is built and one run after the other on numpy otherwise;
        ``"numpy"`` runs them one after the other on numpy; ``"compiled"`` requires the
        kernel.
    output_interval : float, optional
        Sampling of the results, a whole multiple of the step (default: every step).
    progress : callable, optional
        Called with the simulated time after every step.
    names : sequence of str, optional
        Labels of the results.

    Returns
    -------
    list of SimulationResult
        One per system, in order.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import Circle, GuidingField, Static
    >>> from coopgvf.engine.solvers import RK4
    >>> runs = [CooperativeSystem(GuidingField(Circle(1.0), k=k), Static([0.0, 0.0]),
    ...                           positions=[[3.0, 0.0]], thetas=[0.0]) for k in (0.5, 1, 2)]
    >>> results = simulate_batch(runs, 5.0, RK4(0.01), output_interval=0.5)
    >>> [bool(r.path_error[-1, 0] < r.path_error[0, 0]) for r in results]
    [True, True, True]
    """
    from coopgvf.engine.compiled_rk4 import FastRK4, available

    if not isinstance(solver, RK4):
        raise SimulationError(
            f"solver must be an RK4 object (a batch shares its fixed step), got {solver!r}"
        )
    systems = list(systems)
    t_end = _t_end(t_end)
    step = solver.step
    if abs(t_end / step - round(t_end / step)) > 1e-9 * max(1.0, t_end / step):
        raise SimulationError(f"t_end = {t_end:g} s must be a whole number of steps of {step:g} s")
    if output_interval is None:
        output_interval = solver.default_output_interval(t_end)
    output_interval = check_positive("output_interval", output_interval, " (seconds)")
    every = solver.check(t_end, output_interval)
    names = list(names) if names is not None else [""] * len(systems)
    if len(names) != len(systems):
        raise SimulationError(f"names must have {len(systems)} entries, got {len(names)}")
    if solver.engine == "compiled" and not available():
        raise SimulationError(NOT_BUILT)
    if solver.engine == "numpy" or not available():  # the same runs, one by one on numpy
        numpy = RK4(step, "numpy")
        return [simulate(sys_, t_end, numpy, output_interval=output_interval, name=nm)
                for sys_, nm in zip(systems, names, strict=True)]
    if any(getattr(s, "avoidance", None) is not None for s in systems):
        # the safety filter couples a run's agents at every stage: one compiled run each
        one = RK4(step, "compiled")
        return [simulate(sys_, t_end, one, output_interval=output_interval, name=nm)
                for sys_, nm in zip(systems, names, strict=True)]
    fast = FastRK4(systems)
    compiled = RK4(step, "compiled")
    for sys_ in systems:
        check_run_size(sys_, t_end, compiled, output_interval=output_interval,
                       n_targets=len(fast.targets))
    start = _time.perf_counter()
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        raw = fast.run(t_end, step, every, progress)
    wall = (_time.perf_counter() - start) / len(systems)
    return build_results(systems, raw, wall_time=wall, method="rk4", names=names)
