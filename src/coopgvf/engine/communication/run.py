"""The integration loop: the numpy RK4 engine with communication events as hooks at the step
boundaries (:class:`coopgvf.engine.solvers.StepHooks`)."""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from coopgvf.engine.assemble import build_result
from coopgvf.engine.checks import check_run_size
from coopgvf.engine.communication.config import Communication
from coopgvf.engine.communication.log import CommunicationLog
from coopgvf.engine.communication.network import Network
from coopgvf.engine.communication.rhs import Rhs
from coopgvf.engine.result import SimulationResult
from coopgvf.engine.solvers import RK4
from coopgvf.errors import SimulationError

if TYPE_CHECKING:  # pragma: no cover
    from numpy.typing import NDArray

    from coopgvf.engine.system import CooperativeSystem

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
        As :func:`coopgvf.engine.simulate.simulate`; ``attrs`` holds the communication settings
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
    if step is None:
        raise SimulationError("communication needs a fixed RK4 step, e.g. step = 0.01")
    solver = RK4(step, engine="numpy")  # the engine that takes hooks at step boundaries
    t_end = float(t_end)
    if not np.isfinite(t_end) or t_end <= 0:
        raise SimulationError(f"t_end must be a finite number > 0 seconds, got {t_end!r}")
    if not isinstance(comm, Communication):
        raise SimulationError(f"comm must be a Communication, got {type(comm).__name__}")
    plain = system.kinematics.state_size + system.n_agents * (system.dim + 1)
    if system.state_size != plain and not callable(getattr(system, "state_rate", None)):
        raise SimulationError(
            f"communication runs agents whose state is (X, theta), or vehicle systems; a "
            f"{type(system).__name__} has {system.state_size - plain} more states"
        )
    output_interval = solver.step if output_interval is None else float(output_interval)
    every = solver.check(t_end, output_interval)
    check_run_size(system, t_end, solver, output_interval=output_interval)
    comm.check(system, solver.step)

    start = _time.perf_counter()
    net = Network(system, comm, solver.step)
    hooks = _Hooks(system, net, t_end, solver.step, every)
    run = solver.integrate(system, t_end, output_interval, progress=progress, hooks=hooks)
    wall = _time.perf_counter() - start
    log = net.log()
    result = build_result(system, run.t, run.y, status=run.status, message=run.message,
                          nfev=run.nfev, wall_time=wall, method=solver.method, name=name)
    if hooks.rhs.vehicles:  # the commands at the couplings the agents applied, from messages
        system.record_commands(result, run.y, hooks.couplings_at(run.t, run.y))
    result.attrs.update({f"communication_{k}": v for k, v in log.settings.items()})
    result.attrs.update({f"messages_{k}": v for k, v in log.summary().items()})
    return result, log


class _Hooks:
    """The communication events at the step boundaries of the RK4 engine (contract point 8
    of :mod:`coopgvf.engine.solvers`): schedules, deliveries and broadcasts before each step, and
    the consensus from the receivers' estimates in the right-hand side."""

    def __init__(self, system: CooperativeSystem, net: Network, t_end: float, step: float,
                 every: int):
        self.net = net
        self.rhs = Rhs(system, net)
        m, n, N = system.kinematics.state_size, system.dim, system.n_agents
        self.th = slice(m + N * n, m + N * (n + 1))
        # vehicles: k_c c_i applied from each output sample on (the engine samples the state
        # after steps 0, every, 2 every, ... and the last whole step)
        self.every, self.n_steps = every, int(np.floor(t_end / step + 1e-9))
        self.couplings: list[NDArray[np.float64]] = []

    def before_step(self, s: int, t: float, y, rhs):
        net, th = self.net, self.th
        # 1. schedules
        agents, edges = net.schedule(t)
        if not (np.array_equal(agents, net.agent_on) and np.array_equal(edges, net.edge_on)):
            leaving = net.agent_on & ~agents
            if net.comm.continuous and leaving.any():
                k_old = rhs(t, y)  # the leaving agents' last values, as last heard
                net.hold_live(t, y[th], self.rhs.sent_rate(k_old), leaving)
            net.set_activity(agents, edges)
        elif s == 0:
            net.set_activity(agents, edges)
        # 2. messages arrived by t, then 3. broadcasts of this boundary
        net.deliver(t)
        net.update_mask(t)
        k1 = rhs(t, y)
        net.broadcast(s, t, y[th], self.rhs.sent_rate(k1))
        if net.deliver(t):  # zero-delay messages are used at once
            net.update_mask(t)
            k1 = rhs(t, y)
        if self.rhs.vehicles and (s % self.every == 0 or s == self.n_steps):
            self.couplings.append(self.rhs.coupling.copy())
        # 4. the engine's RK4 step, with the estimates evaluated at the stage times
        return k1

    def couplings_at(self, t: NDArray[np.float64], y: NDArray[np.float64]
                     ) -> NDArray[np.float64]:
        """The coupling each vehicle applied from each output sample ``(t[k], y[k])`` on: the
        one of the step that started there, or for samples no step started from (the end of
        the run) the messages held then (none is delivered at ``t_end``)."""
        held = self.couplings[: len(t)]
        held += [self.rhs.coupling_at(t[k], y[k][self.th]) for k in range(len(held), len(t))]
        return np.asarray(held)
