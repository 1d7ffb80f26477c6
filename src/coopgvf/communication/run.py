"""The integration loop: fixed-step RK4 with communication events at the step boundaries."""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.communication.config import Communication
from coopgvf.communication.log import CommunicationLog
from coopgvf.communication.network import _Network
from coopgvf.communication.rhs import _Rhs
from coopgvf.errors import CoopGVFError, SimulationError
from coopgvf.result import SimulationResult, build_result

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.simulation import CooperativeSystem

__all__ = ["simulate_with_communication"]


def simulate_with_communication(
    system: CooperativeSystem,
    comm: Communication,
    t_end: float,
    *,
    step: float,
    output_interval: float | None = None,
    progress: Callable[[float], None] | None = None,
    name: str = "",
) -> tuple[SimulationResult, CommunicationLog]:
    """Integrate ``system`` with the consensus term fed by ``comm``'s messages (fixed-step RK4).

    Parameters
    ----------
    system : CooperativeSystem
        The problem; its formation gives the links (both directions of every edge).
    comm : Communication
        Rate, delay, loss, estimator, timeout and the dropout and topology schedules.
    t_end : float
        Final time, s.
    step : float
        RK4 step, s; the broadcast period must be a whole multiple of it.
    output_interval : float, optional
        Sampling of the stored results, a whole multiple of the step (default: the step).
    progress : callable, optional
        Called with the simulated time after every step.
    name : str
        Label stored in the result.

    Returns
    -------
    result : SimulationResult
        As :func:`coopgvf.simulation.simulate`; ``attrs`` holds the communication settings
        (``communication_*``) and totals (``messages_sent``, ``messages_lost``,
        ``messages_delivered``, ...).
    log : CommunicationLog
        Every message; see :func:`communication_log_to_xarray`.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle
    >>> sys_ = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
    ...     positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 0.0],
    ...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
    >>> res, log = simulate_with_communication(
    ...     sys_, Communication(5.0, delay=0.1, loss=0.2, seed=0), 2.0, step=0.01)
    >>> res.success, log.summary()["sent"], res.attrs["messages_sent"]
    (True, 20, 20)
    """
    t_end = float(t_end)
    if not np.isfinite(t_end) or t_end <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    if step is None:
        raise SimulationError("communication needs a fixed RK4 step, e.g. step = 0.01")
    step = float(step)
    if not np.isfinite(step) or step <= 0:
        raise SimulationError(f"step must be a finite number > 0, got {step!r}")
    if step > t_end:
        raise SimulationError(f"step = {step:g} s is larger than the run (t_end = {t_end:g} s)")
    if not isinstance(comm, Communication):
        raise SimulationError(f"comm must be a Communication, got {type(comm).__name__}")
    plain = system.kinematics.state_size + system.n_agents * (system.dim + 1)
    if system.state_size != plain and not callable(getattr(system, "state_rate", None)):
        raise SimulationError(
            f"communication runs agents whose state is (X, theta), or vehicle systems; a "
            f"{type(system).__name__} has {system.state_size - plain} more states"
        )
    if output_interval is None:
        output_interval = step
    output_interval = float(output_interval)
    ratio = output_interval / step
    every = round(ratio)
    if not np.isfinite(ratio) or every < 1 or abs(ratio - every) > 1e-6 * ratio:
        raise SimulationError(
            f"output_interval = {output_interval:g} s must be a whole multiple of the "
            f"step = {step:g} s"
        )
    from coopgvf.limits import MAX_STORED_NUMBERS

    n_out = int(np.floor(t_end / output_interval)) + 2
    if n_out * system.state_size > MAX_STORED_NUMBERS:
        raise SimulationError(
            f"output_interval = {output_interval:g} s would store {n_out} samples of "
            f"{system.state_size} numbers; choose a larger output interval"
        )
    comm.check(system, step)

    start = _time.perf_counter()
    net = _Network(system, comm, step)
    rhs = _Rhs(system, net)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        ts, ys, status, message, couplings = _run(system, net, rhs, t_end, step, every,
                                                  progress)
    wall = _time.perf_counter() - start
    log = net.log()
    y_all = np.asarray(ys).reshape(len(ts), system.state_size)
    result = build_result(
        system,
        np.asarray(ts),
        y_all,
        status=status,
        message=message,
        nfev=rhs.nfev,
        wall_time=wall,
        method="rk4",
        name=name,
    )
    if rhs.vehicles:  # the commands at the couplings the agents applied, from their messages
        system.record_commands(result, y_all, np.asarray(couplings))
    result.attrs.update({f"communication_{k}": v for k, v in log.settings.items()})
    result.attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return result, log


def _run(system, net: _Network, rhs: _Rhs, t_end, step, every, progress):
    from coopgvf.simulation import rk4_step

    y = system.initial_state()
    ts, ys = [0.0], [y.copy()]
    couplings: list = []  # vehicles: k_c c_i applied at each sample (at the next step's start)
    n_steps = int(np.floor(t_end / step + 1e-9))
    rest = t_end - n_steps * step
    status, message = "success", "the run reached t_end"
    m, n, N = system.kinematics.state_size, system.dim, system.n_agents
    th = slice(m + N * n, m + N * (n + 1))
    t, h = 0.0, step
    try:
        for s in range(1, n_steps + (1 if rest > 1e-9 * step else 0) + 1):
            if s > n_steps:
                h = rest
            # 1. schedules
            agents, edges = net.schedule(t)
            if not (np.array_equal(agents, net.agent_on) and np.array_equal(edges, net.edge_on)):
                leaving = net.agent_on & ~agents
                if net.comm.continuous and leaving.any():
                    k_old = rhs(t, y)  # the leaving agents' last values, as last heard
                    net.hold_live(t, y[th], rhs.sent_rate(k_old), leaving)
                net.set_activity(agents, edges)
            elif s == 1:
                net.set_activity(agents, edges)
            # 2. messages arrived by t, then 3. broadcasts of this boundary
            net.deliver(t)
            net.update_mask(t)
            k1 = rhs(t, y)
            net.broadcast(s - 1, t, y[th], rhs.sent_rate(k1))
            if net.deliver(t):  # zero-delay messages are used at once
                net.update_mask(t)
                k1 = rhs(t, y)
            if rhs.vehicles and len(couplings) < len(ys):
                couplings.append(rhs.coupling.copy())
            # 4. one RK4 step with the estimates evaluated at the stage times
            y = rk4_step(rhs, t, y, h, k1)
            t = s * step if s <= n_steps else t_end
            if not np.all(np.isfinite(y)):
                status = "failed"
                message = f"the state became non-finite at t = {t:.6g} s"
                break
            if s % every == 0 or s > n_steps or s == n_steps:
                ts.append(t)
                ys.append(y)
            if progress is not None:
                progress(t)
    except CoopGVFError as err:
        status, message = "failed", str(err)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted by the user at t = {ts[-1]:.6g} s"
    if rhs.vehicles:  # the last samples: the messages held then (none delivered at t_end)
        for k in range(len(couplings), len(ys)):
            couplings.append(rhs.coupling_at(ts[k], ys[k][th]))
    return ts, ys, status, message, couplings
