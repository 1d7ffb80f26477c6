"""Scenario files with a ``[communication]`` section: :func:`run_scenario`."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from coopgvf.communication.log import CommunicationLog
from coopgvf.communication.run import simulate_with_communication
from coopgvf.errors import CoopGVFError
from coopgvf.result import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.scenario.models import Scenario

__all__ = ["run_scenario"]


def run_scenario(
    scenario: Scenario, progress: Callable[[float], None] | None = None
) -> tuple[SimulationResult, CommunicationLog]:
    """Run a scenario that has a ``[communication]`` section; return the result and the log.

    :meth:`coopgvf.scenario.Scenario.run` calls this and returns the result only.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d", ["t_end=1", "solver.method=rk4", "solver.step=0.01",
    ...                                 "communication.rate=5", "communication.loss=0.2"])
    >>> res, log = run_scenario(sc)
    >>> res.success, log.n_messages
    (True, 10)
    """
    if scenario.communication is None:
        raise CoopGVFError(f"scenario {scenario.name!r} has no [communication] section")
    from coopgvf.simulation import with_time_limit

    s = scenario.solver
    progress = with_time_limit(progress, s.time_limit)
    return simulate_with_communication(
        scenario.build_system(),
        scenario.communication.build(),
        scenario.t_end,
        step=s.step,  # type: ignore[arg-type]
        output_interval=s.output_interval,
        progress=progress,
        name=scenario.name,
    )
