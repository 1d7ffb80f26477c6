"""The checks the engine makes before a run: a run too large for the memory budget
(:func:`check_run_size`) and a first step that would fail (:func:`check_first_step`).

They answer at once, from the sizes and one evaluation of the right-hand side, before anything
runs. They sit below the entry points that call them (:func:`coopgvf.engine.simulate.simulate`
and :func:`~coopgvf.engine.simulate.simulate_batch`, the communication loop
:func:`coopgvf.engine.communication.simulate_with_communication`, and the CLI).
"""

from __future__ import annotations

import numpy as np

from coopgvf.base.limits import MAX_STORED_NUMBERS, MEMORY_BUDGET
from coopgvf.engine.solvers import RK4, Counter, Solver, located
from coopgvf.engine.system import CooperativeSystem
from coopgvf.errors import CoopGVFError, SimulationError

__all__ = ["check_first_step", "check_run_size"]


def check_run_size(
    system: CooperativeSystem,
    t_end: float,
    solver: Solver,
    *,
    output_interval: float,
    n_targets: int = 1,
) -> None:
    """Refuse a run whose large allocations would exceed :data:`coopgvf.base.limits.MEMORY_BUDGET`.

    Two allocations grow with the run: the stored results (``t_end / output_interval``
    samples of the state) and, when the compiled RK4 engine runs it, the target's trajectory
    (every RK4 stage of every step, computed before the agents are stepped;
    :func:`coopgvf.engine.compiled_rk4.trajectory_bytes`). Both are estimated from the sizes alone,
    so
    this answers at once.

    Raises
    ------
    SimulationError
        Naming the estimate and what to change.

    Examples
    --------
    >>> from coopgvf import Circle, GuidingField, Unicycle
    >>> from coopgvf.engine.solvers import RK4
    >>> sys_ = CooperativeSystem(GuidingField(Circle(1.0)), Unicycle([0, 0], 0.0, 1.0, 0.1),
    ...                          positions=[[3.0, 0.0]], thetas=[0.0])
    >>> check_run_size(sys_, 100.0, RK4(0.01), output_interval=0.1)
    >>> check_run_size(sys_, 1e6, RK4(0.01), output_interval=1.0)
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
    if not isinstance(solver, RK4) or not solver.compiled_for(system, t_end):
        return
    from coopgvf.engine.compiled_rk4 import trajectory_bytes

    step = solver.step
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
            Counter(system)(0.0, system.initial_state())
        except SimulationError:
            raise
        except CoopGVFError as err:
            raise SimulationError(located(err, 0.0)) from err
