"""Integrate a cooperative moving-path-following problem as one ODE.

The state is ``y = (zeta, I X_1..I X_N, theta_1..theta_N)``: the target's kinematics and every
agent's position and virtual coordinate, integrated together (the path's expression in
``{I}`` is not available in closed form for a non-holonomic target). The right-hand side is
vectorised over agents.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.coordination import Formation
from coopgvf.errors import CoopGVFError, SimulationError
from coopgvf.field import GuidingField, inertial_command
from coopgvf.kinematics import AbstractKinematics
from coopgvf.limits import MAX_STORED_NUMBERS, MEMORY_BUDGET
from coopgvf.result import SimulationResult, build_result, build_results
from coopgvf.transforms import AbstractTransform

__all__ = [
    "ADAPTIVE_METHODS",
    "MAX_STORED_NUMBERS",
    "CooperativeSystem",
    "TimeLimitExceeded",
    "check_first_step",
    "check_run_size",
    "simulate",
    "with_time_limit",
]

ADAPTIVE_METHODS: tuple[str, ...] = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
"""The adaptive methods of :func:`scipy.integrate.solve_ivp` accepted by :func:`simulate`
(imported only when used: scipy.integrate costs start-up time that RK4 runs do not need)."""


@dataclass
class CooperativeSystem:
    """Everything that defines a cooperative moving-path-following problem.

    Parameters
    ----------
    field : GuidingField
        The non-singular field in ``{P}`` (path and gains ``K``, ``G``).
    kinematics : AbstractKinematics
        The target's ODE, which produces ``zeta(t)``.
    positions : array_like, shape (N, n)
        Agents' initial positions in ``{I}``.
    thetas : array_like, shape (N,)
        Agents' initial virtual coordinates.
    formation : Formation, optional
        Communication graph and offsets; required when ``N > 1`` and ``k_c > 0``.
    k_c : float
        Coordination gain (``>= 0``).
    transform : AbstractTransform, optional
        ``{I} -> {P}``; by default the rigid frame of the kinematics.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import Ellipse, GuidingField, Unicycle, Formation
    >>> sys_ = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)),
    ...     Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
    ...     positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 0.0],
    ...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
    >>> sys_.rhs(0.0, sys_.initial_state()).shape
    (9,)
    """

    field: GuidingField
    kinematics: AbstractKinematics
    positions: ArrayLike
    thetas: ArrayLike
    formation: Formation | None = None
    k_c: float = 0.0
    transform: AbstractTransform | None = None

    def __post_init__(self) -> None:
        if self.transform is None:
            self.transform = self.kinematics.transform()
        n = self.field.dim
        for name, obj in (("kinematics", self.kinematics), ("transform", self.transform)):
            if obj.dim != n:
                raise CoopGVFError(
                    f"the path is {n}-D but the {name} is {obj.dim}-D; they must agree"
                )
        if self.transform.zeta_size != self.kinematics.state_size:
            raise CoopGVFError(
                f"the transform reads a state of {self.transform.zeta_size} entries "
                f"{self.transform.zeta_names} but the kinematics produce "
                f"{self.kinematics.state_size} {self.kinematics.state_names}"
            )
        x = np.asarray(self.positions, dtype=float)
        if x.ndim != 2 or x.shape[1] != n or x.shape[0] < 1:
            raise CoopGVFError(
                f"positions must have shape (N, {n}) with N >= 1, got {np.shape(self.positions)}"
            )
        th = np.asarray(self.thetas, dtype=float).reshape(-1)
        if th.shape != (x.shape[0],):
            raise CoopGVFError(f"thetas must have {x.shape[0]} entries, got {th.shape[0]}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(th))):
            raise CoopGVFError("initial positions and thetas must be finite")
        self.positions, self.thetas = x, th
        k_c = float(self.k_c)
        if not np.isfinite(k_c) or k_c < 0:
            raise CoopGVFError(f"k_c must be a finite number >= 0, got {self.k_c!r}")
        self.k_c = k_c
        if self.formation is not None and self.formation.n_agents != x.shape[0]:
            raise CoopGVFError(
                f"the formation has {self.formation.n_agents} agents but {x.shape[0]} "
                "positions were given"
            )

    # -- layout ---------------------------------------------------------------------------
    @property
    def n_agents(self) -> int:
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        return self.field.dim

    @property
    def state_size(self) -> int:
        return self.kinematics.state_size + self.n_agents * (self.dim + 1)

    def initial_state(self) -> NDArray[np.float64]:
        """``y(0) = (zeta0, I X_1..I X_N, theta_1..theta_N)``."""
        return np.concatenate(
            [self.kinematics.initial_state(), self.positions.ravel(), self.thetas]
        )

    def split(self, y: NDArray[np.float64]):
        """``(zeta, X (..., N, n), theta (..., N))`` views of a state or a stack of states."""
        m, n, N = self.kinematics.state_size, self.dim, self.n_agents
        zeta = y[..., :m]
        x = y[..., m : m + N * n].reshape(y.shape[:-1] + (N, n))
        theta = y[..., m + N * n :]
        return zeta, x, theta

    # -- dynamics -------------------------------------------------------------------------
    def rhs(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dy/dt``: the target's kinematics and every agent's command, vectorised."""
        zeta, x, theta = self.split(y)
        zetadot = self.kinematics.derivative(t, zeta)
        coord = None
        if self.formation is not None and self.k_c:
            coord = self.formation.consensus(theta)
        u, thetadot = inertial_command(
            self.field, self.transform, x, theta, zeta, zetadot, t, coord, self.k_c
        )
        return np.concatenate([zetadot, u.ravel(), thetadot])


def rk4_step(fun, t: float, y: NDArray[np.float64], h: float,
             k1: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """One classical RK4 step of ``y' = fun(t, y)`` (``k1`` may be given when already known)."""
    if k1 is None:
        k1 = fun(t, y)
    k2 = fun(t + 0.5 * h, y + (0.5 * h) * k1)
    k3 = fun(t + 0.5 * h, y + (0.5 * h) * k2)
    k4 = fun(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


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
    coopgvf.simulation.TimeLimitExceeded: over the time limit of 1e-09 s (wall clock), at t = 2.5 s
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


def check_run_size(
    system: CooperativeSystem,
    t_end: float,
    *,
    method: str,
    step: float | None,
    output_interval: float,
    engine: str = "auto",
    n_targets: int = 1,
) -> None:
    """Refuse a run whose large allocations would exceed :data:`coopgvf.limits.MEMORY_BUDGET`.

    Two allocations grow with the run: the stored results (``t_end / output_interval``
    samples of the state) and, when the compiled RK4 engine runs it, the target's trajectory
    (every RK4 stage of every step, computed before the agents are stepped;
    :func:`coopgvf.kernels.trajectory_bytes`). Both are estimated from the sizes alone, so
    this answers at once.

    Raises
    ------
    SimulationError
        Naming the estimate and what to change.

    Examples
    --------
    >>> from coopgvf import Circle, GuidingField, Unicycle
    >>> sys_ = CooperativeSystem(GuidingField(Circle(1.0)), Unicycle([0, 0], 0.0, 1.0, 0.1),
    ...                          positions=[[3.0, 0.0]], thetas=[0.0])
    >>> check_run_size(sys_, 100.0, method="rk4", step=0.01, output_interval=0.1)
    >>> check_run_size(sys_, 1e6, method="rk4", step=0.01, output_interval=1.0)
    Traceback (most recent call last):
    ...
    coopgvf.errors.SimulationError: the compiled RK4 engine computes the target's trajectory \
before the agents': 1e+08 steps of 0.01 s would take 52.8 GB, more than the budget of 2 GB; \
use solver.step >= 0.264 s or t_end <= 3.79e+04 s
    """
    n_out = int(np.floor(t_end / output_interval)) + 2
    if n_out * system.state_size > MAX_STORED_NUMBERS:
        raise SimulationError(
            f"output_interval = {output_interval:g} s would store {n_out} samples of "
            f"{system.state_size} numbers ({8 * n_out * system.state_size / 1e9:.1f} GB); "
            "choose a larger output interval"
        )
    if method.lower() != "rk4" or step is None or engine == "numpy":
        return
    if not _fast_possible(system, t_end, step, engine):
        return
    from coopgvf.kernels import trajectory_bytes

    n_steps = round(t_end / step)
    need = trajectory_bytes(system.dim, n_targets, n_steps)
    if need > MEMORY_BUDGET:
        per_step = need / n_steps
        raise SimulationError(
            f"the compiled RK4 engine computes the target's trajectory before the agents': "
            f"{n_steps:.3g} steps of {step:g} s would take {need / 1e9:.3g} GB, more than the "
            f"budget of {MEMORY_BUDGET / 1e9:g} GB; use solver.step >= "
            f"{t_end * per_step / MEMORY_BUDGET:.3g} s or t_end <= "
            f"{MEMORY_BUDGET / per_step * step:.3g} s"
        )


def check_first_step(system: CooperativeSystem) -> None:
    """Evaluate the right-hand side at ``t = 0`` as a run's first step does, and refuse with
    the run's own message what would stop it there.

    This finds, without running, a transformation whose Jacobian is singular at ``t = 0``, a
    target input that is not real there (``sqrt(t - 5)``), or a right-hand side that is not
    finite.

    Raises
    ------
    SimulationError
        With the message the run would fail with.

    Examples
    --------
    >>> from coopgvf import Circle, GuidingField, Unicycle
    >>> sys_ = CooperativeSystem(GuidingField(Circle(1.0)),
    ...                          Unicycle([0, 0], 0.0, 1.0, "sqrt(t - 5)"),
    ...                          positions=[[3.0, 0.0]], thetas=[0.0])
    >>> check_first_step(sys_)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coopgvf.errors.SimulationError: the right-hand side became non-finite at t = 0 s (the \
target's rate)
    """
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        try:
            _Counter(system)(0.0, system.initial_state())
        except SimulationError:
            raise
        except CoopGVFError as err:
            raise SimulationError(_located(err, 0.0)) from err


def _solver_class(method: str):
    from scipy import integrate

    return getattr(integrate, method)


def _fast_possible(system: CooperativeSystem, t_end: float, step: float, engine: str) -> bool:
    from coopgvf.kernels import available, supports

    if engine not in ("auto", "compiled"):
        raise SimulationError(f"unknown engine {engine!r}; use 'auto', 'compiled' or 'numpy'")
    whole = abs(t_end / step - round(t_end / step)) <= 1e-9 * max(1.0, t_end / step)
    ok = whole and supports(system)
    if engine == "compiled" and not ok:
        raise SimulationError(
            "engine 'compiled' needs a closed-form path on a rigid frame and t_end a whole "
            "number of steps"
        )
    if engine == "compiled" and not available():
        raise SimulationError(
            "engine 'compiled': the compiled kernel is not built (coopgvf needs a C compiler "
            "when it is installed); reinstall with gcc or clang, or use engine 'numpy'"
        )
    return ok and available()


def simulate_batch(
    systems: Sequence[CooperativeSystem],
    t_end: float,
    *,
    step: float,
    output_interval: float | None = None,
    progress: Callable[[float], None] | None = None,
    names: Sequence[str] | None = None,
) -> list[SimulationResult]:
    """Integrate many systems together with fixed-step RK4, as one vectorised system.

    Runs that share the step (a parameter study, random starts) cost far less together than
    one by one: the agents of every run go through one compiled loop, and runs with the same
    target share its kinematics. Each result equals :func:`simulate` of that system with
    ``method="rk4"`` (to round-off).

    Parameters
    ----------
    systems : sequence of CooperativeSystem
        All of one dimension, each with a closed-form path on a rigid frame.
    t_end : float
        Final time, seconds; a whole number of steps.
    step : float
        RK4 step, seconds.
    output_interval : float, optional
        Sampling of the results, a whole multiple of ``step`` (default: every step).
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
    >>> runs = [CooperativeSystem(GuidingField(Circle(1.0), k=k), Static([0.0, 0.0]),
    ...                           positions=[[3.0, 0.0]], thetas=[0.0]) for k in (0.5, 1, 2)]
    >>> results = simulate_batch(runs, 5.0, step=0.01, output_interval=0.5)
    >>> [bool(r.path_error[-1, 0] < r.path_error[0, 0]) for r in results]
    [True, True, True]
    """
    from coopgvf.kernels import FastRK4, available

    systems = list(systems)
    t_end = float(t_end)
    step = float(step)
    if not np.isfinite(t_end) or t_end <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    if not np.isfinite(step) or step <= 0 or step > t_end:
        raise SimulationError(f"step must be in (0, t_end], got {step!r}")
    if abs(t_end / step - round(t_end / step)) > 1e-9 * max(1.0, t_end / step):
        raise SimulationError(f"t_end = {t_end:g} s must be a whole number of steps of {step:g} s")
    output_interval = step if output_interval is None else float(output_interval)
    every = round(output_interval / step)
    if every < 1 or abs(output_interval / step - every) > 1e-6 * every:
        raise SimulationError(
            f"output_interval = {output_interval:g} s must be a whole multiple of the "
            f"step = {step:g} s"
        )
    names = list(names) if names is not None else [""] * len(systems)
    if len(names) != len(systems):
        raise SimulationError(f"names must have {len(systems)} entries, got {len(names)}")
    if not available():  # no compiled kernel: the same runs, one by one on the numpy engine
        return [
            simulate(sys_, t_end, method="rk4", step=step, output_interval=output_interval,
                     engine="numpy", name=nm)
            for sys_, nm in zip(systems, names, strict=True)
        ]
    fast = FastRK4(systems)
    for sys_ in systems:
        check_run_size(sys_, t_end, method="rk4", step=step, output_interval=output_interval,
                       engine="compiled", n_targets=len(fast.targets))
    start = _time.perf_counter()
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        raw = fast.run(t_end, step, every, progress)
    wall = (_time.perf_counter() - start) / len(systems)
    return build_results(systems, raw, wall_time=wall, method="rk4", names=names)


def _output_times(t_end: float, interval: float) -> NDArray[np.float64]:
    n = int(np.floor(t_end / interval + 1e-9))
    times = np.arange(n + 1) * interval
    if t_end - times[-1] > 1e-9 * max(1.0, t_end):
        times = np.append(times, t_end)
    else:
        times[-1] = t_end if abs(times[-1] - t_end) <= 1e-9 * max(1.0, t_end) else times[-1]
    return times


def _fastest_agent(system: CooperativeSystem, t: float, y: NDArray[np.float64]) -> str:
    """Name the agent whose state changes fastest (where a stiff or diverging run fails)."""
    with np.errstate(all="ignore"):
        try:
            dy = system.rhs(t, y)
        except CoopGVFError:
            return "the right-hand side cannot be evaluated there"
    dzeta, dx, dth = system.split(dy)
    if _target_rate_too_large(system, dzeta):
        return "fastest-changing: the target, whose state or rate is beyond the float range"
    rate = np.nan_to_num(np.abs(dx).sum(axis=-1) + np.abs(dth), nan=np.inf)
    return f"fastest-changing: agent {int(np.argmax(rate)) + 1}"


def _target_rate_too_large(system: CooperativeSystem, zetadot: NDArray[np.float64]) -> bool:
    """Whether the target's rate is itself beyond the float range (its norm overflows), so
    that whatever it drives (every agent's feed-forward) cannot be finite either."""
    with np.errstate(over="ignore", invalid="ignore"):
        return not np.isfinite(np.linalg.norm(zetadot))


def _first_bad_agent(system: CooperativeSystem, y: NDArray[np.float64], rate: bool = False
                     ) -> str:
    """Who made a state (or, with ``rate``, a rate) ``y`` non-finite: the target first, as it
    drives all."""
    zeta, x, theta = system.split(y)
    if not np.all(np.isfinite(zeta)):
        return "the target's rate" if rate else "the target's state"
    if _target_rate_too_large(system, zeta):
        return "the target, whose state or rate is beyond the float range"
    bad = ~(np.all(np.isfinite(x), axis=-1) & np.isfinite(theta))
    return f"agent {int(np.argmax(bad)) + 1}"


def simulate(
    system: CooperativeSystem,
    t_end: float,
    *,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    step: float | None = None,
    output_interval: float | None = None,
    max_step: float = np.inf,
    progress: Callable[[float], None] | None = None,
    name: str = "",
    engine: str = "auto",
    time_limit: float | None = None,
) -> SimulationResult:
    """Integrate ``system`` from ``t = 0`` to ``t_end`` and return one result object.

    Parameters
    ----------
    system : CooperativeSystem
        The problem.
    t_end : float
        Final time, seconds (``> 0``).
    method : str
        ``"rk4"`` (fixed step, needs ``step``) or an adaptive method of
        :func:`scipy.integrate.solve_ivp`: RK23, RK45, DOP853 (default), Radau, BDF, LSODA.
    rtol, atol : float
        Tolerances of adaptive methods (defaults reach path errors of 1e-6 and agree with an
        independent implementation to better than 1e-6 on the paper's cases).
    step : float, optional
        Step of the fixed-step RK4 method, seconds.
    output_interval : float, optional
        Sampling interval of the stored results (default ``t_end / 1500`` for adaptive
        methods, capped at 0.01 s, and the step for RK4; with RK4 it must be a multiple of
        the step).
    max_step : float
        Largest step of adaptive methods.
    progress : callable, optional
        Called with the current simulated time after every accepted step.
    name : str
        Label stored in the result.
    engine : {"auto", "compiled", "numpy"}
        For RK4: ``"auto"`` uses the compiled loop of :mod:`coopgvf.kernels` when the system
        allows it (closed-form path on a rigid frame, ``t_end`` a whole number of steps) and
        numpy otherwise; ``"compiled"`` requires it; ``"numpy"`` never uses it. Both compute
        the same numbers (to round-off).
    time_limit : float, optional
        Seconds (wall clock) after which the run stops, marked ``"failed"`` with the samples
        computed so far (:func:`with_time_limit`). No limit by default.

    Raises
    ------
    SimulationError
        For bad arguments, and for a run too large for :data:`coopgvf.limits.MEMORY_BUDGET`
        (:func:`check_run_size`).

    Returns
    -------
    SimulationResult
        ``status`` is ``"success"``, ``"failed"`` (the message says why and when; the result
        holds every sample computed before) or ``"interrupted"`` (Ctrl-C).

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import Circle, GuidingField, Static
    >>> sys_ = CooperativeSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
    ...                          positions=[[3.0, 0.0]], thetas=[0.0])
    >>> res = simulate(sys_, 10.0)
    >>> res.success, bool(res.path_error[-1, 0] < 1e-4)
    (True, True)
    """
    t_end = float(t_end)
    if not np.isfinite(t_end) or t_end <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    fixed = method.lower() == "rk4"
    if fixed:
        if step is None:
            raise SimulationError("method 'rk4' needs a step (solver.step), e.g. 0.01")
        step = float(step)
        if not np.isfinite(step) or step <= 0:
            raise SimulationError(f"step must be a finite number > 0, got {step!r}")
        if step > t_end:
            raise SimulationError(f"step = {step:g} s is larger than the run (t_end = {t_end:g} s)")
    elif method not in ADAPTIVE_METHODS:
        raise SimulationError(
            f"unknown method {method!r}; use 'rk4' or one of {', '.join(ADAPTIVE_METHODS)}"
        )
    else:
        for nm, v in (("rtol", rtol), ("atol", atol)):
            if not np.isfinite(v) or v <= 0:
                raise SimulationError(f"{nm} must be a finite number > 0, got {v!r}")
    if output_interval is None:
        output_interval = step if fixed else min(0.01, t_end / 1500)
    output_interval = float(output_interval)
    if not np.isfinite(output_interval) or output_interval <= 0:
        raise SimulationError(f"output_interval must be > 0, got {output_interval!r}")
    check_run_size(system, t_end, method=method, step=step, output_interval=output_interval,
                   engine=engine)
    progress = with_time_limit(progress, time_limit)
    every = 1
    if fixed:
        ratio = output_interval / step
        every = round(ratio)
        if every < 1 or abs(ratio - every) > 1e-6 * ratio:
            raise SimulationError(
                f"output_interval = {output_interval:g} s must be a whole multiple of the "
                f"step = {step:g} s"
            )
    t_out = _output_times(t_end, output_interval)

    start = _time.perf_counter()
    if fixed and engine != "numpy" and _fast_possible(system, t_end, step, engine):
        from coopgvf.kernels import FastRK4

        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            ((ts, ys, status, message, nfev),) = FastRK4([system]).run(
                t_end, step, every, progress
            )
        return build_result(
            system, ts, ys, status=status, message=message, nfev=nfev,
            wall_time=_time.perf_counter() - start, method=method, name=name,
        )
    runner = _run_rk4 if fixed else _run_adaptive
    kwargs = (
        {"step": step, "every": every}
        if fixed
        else {"method": _solver_class(method), "rtol": rtol, "atol": atol, "max_step": max_step}
    )
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        ts, ys, status, message, nfev = runner(system, t_end, t_out, progress=progress, **kwargs)
    wall = _time.perf_counter() - start
    return build_result(
        system,
        np.asarray(ts),
        np.asarray(ys).reshape(len(ts), system.state_size),
        status=status,
        message=message,
        nfev=nfev,
        wall_time=wall,
        method=method,
        name=name,
    )


def _located(err: CoopGVFError, t: float) -> str:
    """The error's message, with the time and the target named when it does not say them."""
    from coopgvf.errors import TransformError

    text = str(err)
    if "t = " not in text:
        who = " (the target)" if isinstance(err, TransformError) else ""
        text = f"after t = {t:.6g} s{who}: {text}"
    return text


class _Counter:
    def __init__(self, system: CooperativeSystem):
        self.system = system
        self.nfev = 0

    def __call__(self, t, y):
        self.nfev += 1
        dy = self.system.rhs(t, y)
        if not np.all(np.isfinite(dy)):
            raise SimulationError(
                f"the right-hand side became non-finite at t = {t:.6g} s "
                f"({_first_bad_agent(self.system, dy, rate=True)})"
            )
        return dy


def _run_adaptive(system, t_end, t_out, *, method, rtol, atol, max_step, progress):
    fun = _Counter(system)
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
                    f"({_first_bad_agent(system, solver.y)})"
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
        status, message = "failed", _located(err, ts[-1])
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    return ts, ys, status, message, fun.nfev


def _run_rk4(system, t_end, t_out, *, step, every, progress):
    counter = _Counter(system)
    rhs = counter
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
            y = rk4_step(rhs, t, y, h)
            t = s * step if s <= n_steps else t_end
            if not np.all(np.isfinite(y)):
                status = "failed"
                message = (
                    f"the state became non-finite at t = {t:.6g} s ({_first_bad_agent(system, y)})"
                )
                break
            if s % every == 0 or s > n_steps or s == n_steps:
                ts.append(t)
                ys.append(y)
            if progress is not None:
                progress(t)
    except CoopGVFError as err:
        status, message = "failed", _located(err, t)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    return ts, ys, status, message, counter.nfev
