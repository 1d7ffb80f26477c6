"""The whole scenario: the :class:`Scenario` model, its checks across sections, and the
library objects it builds and runs."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from coopgvf.errors import ScenarioError
from coopgvf.limits import MAX_AGENTS, MAX_OUTPUT_SAMPLES
from coopgvf.scenario.agents import AgentSpec, EdgeSpec, RingSpec, _ring_positions
from coopgvf.scenario.base import _check_length, _Model, _section, key_path
from coopgvf.scenario.communication import CommunicationSpec
from coopgvf.scenario.environment import ControlSpec, EnvironmentSpec, OriginSpec, check_jsbsim
from coopgvf.scenario.field import FieldSpec
from coopgvf.scenario.paths import PathSpec
from coopgvf.scenario.safety import SafetySpec
from coopgvf.scenario.solver import SolverSpec
from coopgvf.scenario.targets import TargetSpec
from coopgvf.scenario.transforms import TransformSpec
from coopgvf.scenario.values import PositiveNumber

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.result import SimulationResult
    from coopgvf.simulation import CooperativeSystem


class Scenario(_Model):
    """A whole scenario: what a TOML file holds, validated (see :mod:`coopgvf.scenario`).

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> sc = load_scenario("paper-2d")
    >>> sc.target.kind, round(sc.target.heading, 6), sc.solver.method
    ('unicycle', 0.785398, 'DOP853')
    >>> sc.build_system().n_agents
    2
    """

    _system: Any = PrivateAttr(default=None)  # the objects built when validated

    def __eq__(self, other: object) -> bool:  # the built objects are a cache, not content
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.__dict__ == other.__dict__

    __hash__ = _Model.__hash__

    name: Annotated[str, Field(strict=True, min_length=1)]
    description: Annotated[str, Field(strict=True)] = ""
    dimension: Literal[2, 3]
    t_end: PositiveNumber
    path: PathSpec
    target: TargetSpec
    transform: TransformSpec | None = None
    field: FieldSpec = FieldSpec()
    agents: list[AgentSpec] = []  # noqa: RUF012  (pydantic copies it)
    edges: list[EdgeSpec] = []  # noqa: RUF012  (pydantic copies it)
    ring: RingSpec | None = None
    solver: SolverSpec = SolverSpec()
    communication: CommunicationSpec | None = None
    # JSBSim flights (coopgvf.aircraft)
    control: ControlSpec | None = Field(
        None, description="JSBSim agents: the rates of the on-board guidance and of JSBSim.")
    environment: EnvironmentSpec | None = Field(
        None, description="JSBSim or fixed-wing agents: steady wind, and JSBSim's turbulence "
        "(calm air when absent).")
    origin: OriginSpec | None = Field(
        None, description="JSBSim agents: the WGS84 point where {I} (east, north, up) starts.")
    safety: SafetySpec | None = Field(
        None, description="`coopgvf fly`: the volume the vehicles must stay in.")

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        dim = self.dimension
        self.path.check(dim, "path")
        self.target.check(dim, "target")
        if isinstance(self.field.k, list):
            _check_length(self.field.k, dim, "field.k", dim)
        if isinstance(self.field.g_x, list):
            _check_length(self.field.g_x, dim, "field.g_x", dim)
        if self.transform is not None and self.transform.kind == "expression":
            _check_length(self.transform.components, dim, "transform.components", dim)
        self._check_agents()
        self._check_solver()
        # the library's own checks (graph, path, transform); the objects are kept for the run
        self._system = self._build_system()
        self._check_size()
        return self

    @model_validator(mode="after")
    def _check_jsbsim(self) -> Scenario:
        check_jsbsim(self)
        return self

    @model_validator(mode="after")
    def _check_communication(self) -> Scenario:
        if self.communication is not None:
            self.communication.check(self)
        return self

    def _check_agents(self) -> None:
        dim = self.dimension
        if self.ring is not None:
            if self.agents or self.edges:
                raise ScenarioError(
                    "ring: [ring] generates the agents and a ring graph; remove the "
                    "[[agents]] and [[edges]] tables, or remove [ring]"
                )
            return
        if not self.agents:
            raise ScenarioError("agents: no agents; add [[agents]] tables or a [ring] section")
        if len(self.agents) > MAX_AGENTS:
            raise ScenarioError(
                f"agents: {len(self.agents)} [[agents]] tables, more than the {MAX_AGENTS} "
                "agents a scenario may have"
            )
        for k, agent in enumerate(self.agents):
            _check_length(agent.position, dim, key_path("agents", k, "position"), dim)
            wanted = {"unicycle": 2, "fixed-wing": 3, "jsbsim": 3}.get(agent.model, dim)
            if wanted != dim:
                raise ScenarioError(
                    f"{key_path('agents', k, 'model')}: model {agent.model!r} is {wanted}-D "
                    f"only, but the scenario is {dim}-D (dimension = {dim})"
                )
            if agent.model == "jsbsim" and self.communication is not None:
                raise ScenarioError(
                    f"{key_path('agents', k, 'model')}: model 'jsbsim' does not run with "
                    "[communication] (its flight loop has its own ideal links); remove one of "
                    "them"
                )
        if len(self.agents) > 1 and self.field.k_c > 0 and not self.edges:
            raise ScenarioError(
                f"edges: {len(self.agents)} agents with field.k_c = {self.field.k_c:g} > 0 need "
                "a communication graph; add [[edges]] tables (or use [ring], or set k_c = 0)"
            )

    def _check_solver(self) -> None:
        s, t_end = self.solver, self.t_end
        if s.method == "rk4":
            if s.step is None:
                raise ScenarioError("solver.step: method 'rk4' needs a step, e.g. step = 0.01")
            if s.step > t_end:
                raise ScenarioError(
                    f"solver.step: {s.step:g} s is larger than the run (t_end = {t_end:g} s)"
                )
        if s.output_interval is not None and s.output_interval > t_end:
            raise ScenarioError(
                f"solver.output_interval: {s.output_interval:g} s is larger than the run "
                f"(t_end = {t_end:g} s)"
            )
        interval = self.output_interval()
        if t_end / interval > MAX_OUTPUT_SAMPLES:
            given = "" if s.output_interval is not None else " (the default)"
            raise ScenarioError(
                f"solver.output_interval: t_end / output_interval = {t_end:g} / {interval:g}"
                f"{given} would store {t_end / interval:.3g} samples, more than "
                f"{MAX_OUTPUT_SAMPLES:g}; set solver.output_interval >= "
                f"{t_end / MAX_OUTPUT_SAMPLES:g}"
            )
        if s.method == "rk4":
            ratio = interval / s.step  # type: ignore[operator]
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise ScenarioError(
                    f"solver.output_interval: {interval:g} s must be a whole multiple of "
                    f"solver.step = {s.step:g} s"
                )

    def _check_size(self) -> None:
        """Refuse at once a run whose stored results or precomputed target trajectory would
        exceed the memory budget (:func:`coopgvf.simulation.check_run_size`)."""
        from coopgvf.errors import CoopGVFError
        from coopgvf.simulation import check_run_size

        s = self.solver
        try:
            check_run_size(self._system, self.t_end, method=s.method, step=s.step,
                           output_interval=self.output_interval())
        except CoopGVFError as err:
            raise ScenarioError(str(err)) from err

    # -- building ------------------------------------------------------------------------
    def output_interval(self) -> float:
        """The sampling interval the run will use (the solver's default when not given)."""
        s = self.solver
        if s.output_interval is not None:
            return s.output_interval
        if s.method == "rk4" and s.step is not None:
            return s.step
        return min(0.01, self.t_end / 1500)

    def build_system(self) -> CooperativeSystem:
        """The library objects this scenario describes, as one :class:`CooperativeSystem`.

        They are built (and checked) once, when the scenario is validated; this returns them.

        Raises
        ------
        ScenarioError
            Naming the section whose objects the library refused.
        """
        if self._system is None:
            self._system = self._build_system()
        return self._system

    def _build_system(self) -> CooperativeSystem:
        from coopgvf.coordination import Formation
        from coopgvf.field import GuidingField
        from coopgvf.simulation import CooperativeSystem

        dim = self.dimension
        with _section("path"):
            path = self.path.build(dim)
        with _section("target"):
            kinematics = self.target.build()
        transform = None
        if self.transform is not None:
            with _section("transform"):
                transform = self.transform.build(kinematics)
        with _section("field"):
            f = self.field
            field = GuidingField(path, k=f.k, g=f.g, g_x=f.g_x, direction=f.direction)
        if self.ring is not None:
            ring = self.ring
            if path.period is None:
                raise ScenarioError(
                    f"ring: [ring] spreads the agents over the period of a closed path, but "
                    f"the path (kind {self.path.kind!r}) is open or has no known period; use a "
                    "closed path (or give path.period), or list [[agents]] and [[edges]]"
                )
            positions = _ring_positions(ring, kinematics.initial_state()[:dim])
            thetas = np.full(ring.agents, ring.theta)
            with _section("ring"):
                formation = Formation.ring(ring.agents, path.period)
        else:
            positions = np.array([a.position for a in self.agents], dtype=float)
            thetas = np.array([a.theta for a in self.agents], dtype=float)
            formation = None
            if self.edges:
                with _section("edges"):
                    formation = Formation(
                        len(self.agents),
                        [tuple(e.between) for e in self.edges],
                        offsets=[e.delta for e in self.edges],
                        weights=[e.weight for e in self.edges],
                    )
        if self.ring is None and not all(a.plain for a in self.agents):
            from coopgvf.vehicle_system import VehicleSystem

            vehicles = []
            for k, agent in enumerate(self.agents):
                with _section(key_path("agents", k)):
                    vehicles.append(agent.vehicle())
            headings = [math.nan if a.heading is None else a.heading for a in self.agents]
            with _section("agents"):
                return VehicleSystem(
                    field, kinematics, positions=positions, thetas=thetas,
                    formation=formation, k_c=f.k_c, transform=transform, vehicles=vehicles,
                    headings=headings,
                    # the kinematic fixed-wing in [environment] wind (JSBSim agents: their own)
                    wind=(self.environment.wind if self.environment is not None and all(
                        a.model == "fixed-wing" for a in self.agents) else None),
                )
        with _section("scenario"):
            return CooperativeSystem(
                field,
                kinematics,
                positions=positions,
                thetas=thetas,
                formation=formation,
                k_c=f.k_c,
                transform=transform,
            )

    def simulate_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`coopgvf.simulation.simulate` besides the system."""
        s = self.solver
        return {
            "t_end": self.t_end,
            "method": s.method,
            "rtol": s.rtol,
            "atol": s.atol,
            "step": s.step,
            "output_interval": s.output_interval,
            "name": self.name,
            "time_limit": s.time_limit,
        }

    def run(self, progress=None) -> SimulationResult:
        """Build the system and simulate it (``progress`` as in ``simulate``).

        With a ``[communication]`` section the run goes through
        :func:`coopgvf.communication.run_scenario` (which also returns the message log);
        ``model = "jsbsim"`` agents fly on JSBSim (:func:`coopgvf.aircraft.fly_scenario`).
        """
        if any(a.model == "jsbsim" for a in self.agents):
            from coopgvf.aircraft import fly_scenario

            return fly_scenario(self, progress=progress)
        if self.communication is not None:
            from coopgvf.communication import run_scenario

            return run_scenario(self, progress=progress)[0]
        from coopgvf.simulation import simulate

        return simulate(self.build_system(), **self.simulate_kwargs(), progress=progress)

    @property
    def source_text(self) -> str:
        """This scenario as TOML (:func:`coopgvf.scenario.dump_scenario`), to store with results."""
        from coopgvf.scenario.loader import dump_scenario

        return dump_scenario(self)
