"""Running a scenario: the one place that picks the engine a :class:`~coopgvf.scenario.Scenario`
runs on.

The scenario only describes a run (it builds the system, the communication model, the flight
settings and the solver's options); this module runs it, on exactly one engine:

1. ``model = "jsbsim"`` agents fly on JSBSim
   (:func:`coopgvf.engine.jsbsim_flight.simulate_flight_with_log`, the
   fixed-rate loop of on-board controllers; a ``[communication]`` section acts at its
   guidance ticks);
2. a ``[communication]`` section runs the sampled, delayed, lossy exchange of ``theta``
   (:func:`coopgvf.engine.communication.simulate_with_communication`), which also returns the
   message log;
3. anything else is integrated by :func:`coopgvf.engine.simulate.simulate` (numpy or compiled
   RK4, or an adaptive solver, as ``[solver]`` says).

:func:`write_run` writes a run's folder: the results with the scenario's text and output
precision, and the message log of a run with communication.

Examples
--------
>>> from coopgvf.scenario import load_scenario
>>> result = run(load_scenario("paper-2d", ["t_end=1"]))
>>> result.success, result.n_agents
(True, 2)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.communication import CommunicationLog
    from coopgvf.engine.result import SimulationResult
    from coopgvf.scenario import Scenario

__all__ = ["engine", "geometry", "load_run", "run", "run_jsbsim", "run_with_log", "write_run"]

Progress = Callable[[float], None]


def engine(scenario: Scenario) -> str:
    """The engine :func:`run` picks for ``scenario``: ``"jsbsim"``, ``"communication"`` or
    ``"simulate"``.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> engine(load_scenario("escort-c172")), engine(load_scenario("paper-2d"))
    ('jsbsim', 'simulate')
    """
    if any(a.model == "jsbsim" for a in scenario.agents):
        return "jsbsim"
    if scenario.communication is not None:
        return "communication"
    return "simulate"


def run_with_log(
    scenario: Scenario, progress: Progress | None = None
) -> tuple[SimulationResult, CommunicationLog | None]:
    """Run ``scenario`` on its engine (see the module's notes); return the result and the
    communication's message log (``None`` without a ``[communication]`` section).

    Parameters
    ----------
    scenario : Scenario
        A validated scenario (:func:`coopgvf.scenario.load_scenario`).
    progress : callable, optional
        Called with the simulated time as the run advances (as in
        :func:`coopgvf.engine.simulate.simulate`); ``solver.time_limit`` is applied on top of it.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d", ["t_end=1", "solver.method=rk4", "solver.step=0.01",
    ...                                 "communication.rate=5", "communication.loss=0.2"])
    >>> res, log = run_with_log(sc)
    >>> res.success, log.n_messages
    (True, 10)
    """
    kind = engine(scenario)
    if kind == "jsbsim":
        from coopgvf.engine.jsbsim_flight import simulate_flight_with_log

        return simulate_flight_with_log(scenario.build_system(), scenario.flight_settings(),
                            scenario.t_end, output_interval=scenario.output_interval(),
                            name=scenario.name, progress=progress)
    if kind == "communication":
        from coopgvf.engine.communication.run import simulate_with_communication
        from coopgvf.engine.simulate import with_time_limit

        s = scenario.solver
        return simulate_with_communication(
            scenario.build_system(),
            scenario.communication.build(),  # type: ignore[union-attr]
            scenario.t_end,
            step=s.step,  # type: ignore[arg-type]
            output_interval=s.output_interval,
            progress=with_time_limit(progress, s.time_limit),
            name=scenario.name,
        )
    from coopgvf.engine.simulate import simulate

    return simulate(scenario.build_system(), **scenario.simulate_kwargs(), progress=progress), None


def run_jsbsim(scenario: Scenario, *, progress: Progress | None = None,
                 **kwargs: Any) -> SimulationResult:
    """Fly a scenario whose agents have ``model = "jsbsim"`` on JSBSim.

    ``kwargs`` go to :func:`coopgvf.engine.jsbsim_flight.simulate_flight` (e.g. ``recorder``); the
    system, the
    flight settings, ``t_end``, the output interval and the name come from the scenario
    (:meth:`~coopgvf.scenario.Scenario.flight_settings`).
    """
    from coopgvf.engine.jsbsim_flight import simulate_flight

    return simulate_flight(scenario.build_system(), scenario.flight_settings(), scenario.t_end,
               output_interval=scenario.output_interval(), name=scenario.name,
               progress=progress, **kwargs)


def run(scenario: Scenario, progress: Progress | None = None) -> SimulationResult:
    """Run ``scenario`` on its engine and return the result (:func:`run_with_log` without
    the message log)."""
    return run_with_log(scenario, progress)[0]


def write_run(scenario: Scenario, result: SimulationResult, directory: str | os.PathLike, *,
              log: CommunicationLog | None = None, figures: bool = True,
              formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write the run folder of ``scenario``'s ``result``
    (:func:`coopgvf.outputs.run_data.write_results`):
    (:func:`coopgvf.outputs.saved_run.write_run_folder`): ``results.nc`` at
    ``solver.output_precision``,
    ``summary.json``, the scenario as TOML,
    the figures (in ``formats``) unless ``figures`` is False, and ``communication.nc`` when a
    message ``log`` is given. ``directory`` should have been prepared by
    :func:`coopgvf.outputs.run_data.prepare_output`.
    Returns the paths written.

    Examples
    --------
    >>> import tempfile
    >>> from coopgvf.outputs.saved_run import prepare_run
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d", ["t_end=1"])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = prepare_run(Path(tmp) / "run", figures=False)
    ...     names = sorted(p.name for p in write_run(sc, run(sc), out, figures=False))
    >>> "results.nc" in names and "scenario.toml" in names
    True
    """
    from coopgvf.outputs.saved_run import write_run_folder

    extra = {}
    if log is not None:
        from coopgvf.engine.communication import communication_log_to_xarray

        ds = communication_log_to_xarray(log)
        extra["communication.nc"] = lambda p: ds.to_netcdf(p, engine="netcdf4")
    return write_run_folder(result, directory, scenario_text=scenario.source_text, figures=figures,
                            extra=extra, precision=scenario.solver.output_precision,
                            formats=formats)


def geometry(text: str, source: str) -> tuple[Any, Any]:
    """The path and transformation of the scenario ``text`` stored in a run's results
    (``source`` names the file in messages): the :data:`coopgvf.outputs.saved_run.Geometry` that
    :func:`load_run` and the commands ``plot``, ``animate``, ``view`` and ``export`` use."""
    from coopgvf.scenario import load_text

    system = load_text(text, source=source).build_system()
    return system.field.path, system.transform


def load_run(directory: str | os.PathLike) -> SimulationResult:
    """Read a run folder back as a result, with the path and transformation of its stored
    scenario (:func:`coopgvf.outputs.saved_run.read_run_folder` with :func:`geometry`).

    Examples
    --------
    >>> import tempfile
    >>> from coopgvf.outputs.saved_run import prepare_run
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d", ["t_end=1"])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = prepare_run(Path(tmp) / "run", figures=False)
    ...     _ = write_run(sc, run(sc), out, figures=False)
    ...     back = load_run(out)
    >>> type(back.path).__name__, back.n_agents
    ('Ellipse', 2)
    """
    from coopgvf.outputs.saved_run import read_run_folder

    return read_run_folder(directory, geometry)
