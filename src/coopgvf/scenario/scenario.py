"""The whole scenario: the :class:`Scenario` model, its checks across sections, and the
library objects it builds (it runs nothing: :mod:`coopgvf.scenario.runner` runs a scenario)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from coopgvf.base.limits import MAX_AGENTS, MAX_OUTPUT_SAMPLES
from coopgvf.errors import ScenarioError
from coopgvf.scenario.agents import AgentSpec, EdgeSpec, RingSpec, ring_positions
from coopgvf.scenario.avoidance import AvoidanceSpec
from coopgvf.scenario.base import Model, check_length, in_section, key_path
from coopgvf.scenario.communication import CommunicationSpec
from coopgvf.scenario.defaults import warn_silent_defaults
from coopgvf.scenario.environment import ControlSpec, EnvironmentSpec, OriginSpec, check_jsbsim
from coopgvf.scenario.field import FieldSpec
from coopgvf.scenario.paths import PathSpec
from coopgvf.scenario.safety import SafetySpec
from coopgvf.scenario.solver import SolverSpec
from coopgvf.scenario.targets import TargetSpec
from coopgvf.scenario.transforms import TransformSpec
from coopgvf.scenario.values import PositiveNumber

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.jsbsim_flight import FlightSettings
    from coopgvf.engine.system import CooperativeSystem
    from coopgvf.model.controller import Controller


class Scenario(Model):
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

    __hash__ = Model.__hash__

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
    avoidance: AvoidanceSpec | None = Field(
        None, description="The safety filter: agents keep a separation and clear obstacles "
        "(docs/avoidance.md); none when absent.")
    # JSBSim flights (coopgvf.engine.jsbsim_flight)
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
            check_length(self.field.k, dim, "field.k", dim)
        if isinstance(self.field.g_x, list):
            check_length(self.field.g_x, dim, "field.g_x", dim)
        if self.transform is not None and self.transform.kind == "expression":
            check_length(self.transform.components, dim, "transform.components", dim)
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
    def _warn_silent_defaults(self) -> Scenario:
        warn_silent_defaults(self)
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
            check_length(agent.position, dim, key_path("agents", k, "position"), dim)
            wanted = {"unicycle": 2, "fixed-wing": 3, "jsbsim": 3}.get(agent.model, dim)
            if wanted != dim:
                raise ScenarioError(
                    f"{key_path('agents', k, 'model')}: model {agent.model!r} is {wanted}-D "
                    f"only, but the scenario is {dim}-D (dimension = {dim})"
                )
        if len(self.agents) > 1 and self.field.k_c > 0 and not self.edges:
            raise ScenarioError(
                f"edges: {len(self.agents)} agents with field.k_c = {self.field.k_c:g} > 0 need "
                "a communication graph; add [[edges]] tables (or use [ring], or set k_c = 0)"
            )

    def _check_solver(self) -> None:
        from coopgvf.engine.solvers import SolverOptionError

        s, t_end = self.solver, self.t_end
        try:  # the solver object's own rules, under the scenario's names
            solver = s.build()
            if s.output_interval is not None and s.output_interval > t_end:
                raise ScenarioError(
                    f"solver.output_interval: {s.output_interval:g} s is larger than the run "
                    f"(t_end = {t_end:g} s)"
                )
            interval = self.output_interval()
            if t_end / interval > MAX_OUTPUT_SAMPLES:
                given = "" if s.output_interval is not None else " (the default)"
                raise ScenarioError(
                    f"solver.output_interval: t_end / output_interval = {t_end:g} / "
                    f"{interval:g}{given} would store {t_end / interval:.3g} samples, more "
                    f"than {MAX_OUTPUT_SAMPLES:g}; set solver.output_interval >= "
                    f"{t_end / MAX_OUTPUT_SAMPLES:g}"
                )
            solver.check(t_end, interval)
        except SolverOptionError as err:
            raise ScenarioError(f"solver.{err.option}: {err.detail}") from err

    def _check_size(self) -> None:
        """Refuse at once a run whose stored results or precomputed target trajectory would
        exceed the memory budget (:func:`coopgvf.engine.checks.check_run_size`)."""
        from coopgvf.engine.checks import check_run_size
        from coopgvf.errors import CoopGVFError

        s = self.solver
        try:
            check_run_size(self._system, self.t_end, s.build(),
                           output_interval=self.output_interval())
        except CoopGVFError as err:
            raise ScenarioError(str(err)) from err

    # -- building ------------------------------------------------------------------------
    def output_interval(self) -> float:
        """The sampling interval the run will use (the solver's default when not given)."""
        s = self.solver
        if s.output_interval is not None:
            return s.output_interval
        return s.build().default_output_interval(self.t_end)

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
        from coopgvf.engine.system import CooperativeSystem
        from coopgvf.model.field import GuidingField
        from coopgvf.model.formation import Formation

        dim = self.dimension
        with in_section("path"):
            path = self.path.make(dim)
        with in_section("target"):
            kinematics = self.target.build()
        transform = None
        if self.transform is not None:
            with in_section("transform"):
                transform = self.transform.build(kinematics)
        with in_section("field"):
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
            positions = ring_positions(ring, kinematics.initial_state()[:dim])
            thetas = np.full(ring.agents, ring.theta)
            with in_section("ring"):
                formation = Formation.ring(ring.agents, path.period)
        else:
            positions = np.array([a.position for a in self.agents], dtype=float)
            thetas = np.array([a.theta for a in self.agents], dtype=float)
            formation = None
            if self.edges:
                with in_section("edges"):
                    formation = Formation(
                        len(self.agents),
                        [tuple(e.between) for e in self.edges],
                        offsets=[e.delta for e in self.edges],
                        weights=[e.weight for e in self.edges],
                    )
        avoidance = None
        if self.avoidance is not None:
            with in_section("avoidance"):
                avoidance = self.avoidance.build(dim)
            for k, agent in enumerate(self.agents):
                if agent.model in ("fixed-wing", "jsbsim"):
                    raise ScenarioError(
                        f"avoidance: {key_path('agents', k, 'model')} is {agent.model!r}; the "
                        "safety filter steers integrator and unicycle agents only (fixed-wing "
                        "avoidance is not implemented)")
        if self.ring is None and not all(a.plain for a in self.agents):
            from coopgvf.engine.vehicle_system import VehicleSystem

            vehicles = []
            for k, agent in enumerate(self.agents):
                with in_section(key_path("agents", k)):
                    vehicles.append(agent.vehicle())
            headings = [math.nan if a.heading is None else a.heading for a in self.agents]
            with in_section("agents"):
                return VehicleSystem(
                    field, kinematics, positions=positions, thetas=thetas,
                    formation=formation, k_c=f.k_c, transform=transform, vehicles=vehicles,
                    headings=headings,
                    # the kinematic fixed-wing in [environment] wind (JSBSim agents: their own)
                    wind=(self.environment.wind if self.environment is not None and all(
                        a.model == "fixed-wing" for a in self.agents) else None),
                    avoidance=avoidance,
                )
        with in_section("scenario"):
            return CooperativeSystem(
                field,
                kinematics,
                positions=positions,
                thetas=thetas,
                formation=formation,
                k_c=f.k_c,
                transform=transform,
                avoidance=avoidance,
            )

    def simulate_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`coopgvf.engine.simulate.simulate` besides the system (the
        solver object under ``"solver"``)."""
        s = self.solver
        return {
            "t_end": self.t_end,
            "solver": s.build(),
            "output_interval": s.output_interval,
            "name": self.name,
            "time_limit": s.time_limit,
        }

    def flight_settings(self) -> FlightSettings:
        """What a JSBSim flight needs besides the system
        (:class:`coopgvf.engine.jsbsim_flight.FlightSettings`):
        each agent's aircraft and initial airspeed (``initial_speed``, else the middle of
        ``[v_min, v_max]``; NaN for an agent that is not ``model = "jsbsim"``), the
        ``[origin]``, the ``[control]`` rates and the ``[environment]`` (their defaults when
        a section is absent), and the ``[communication]`` model if any.

        Examples
        --------
        >>> from coopgvf.scenario import load_scenario
        >>> s = load_scenario("escort-c172").flight_settings()
        >>> s.rate, s.physics_rate, s.aircraft[0]
        (50.0, 120.0, 'c172x')
        """
        from coopgvf.engine.jsbsim_flight import FlightSettings
        from coopgvf.model.geodesy import LocalFrame

        system = self.build_system()
        control = self.control or ControlSpec()
        env = self.environment or EnvironmentSpec()
        origin = self.origin or OriginSpec()
        speeds = []
        for i, a in enumerate(self.agents):
            if a.model != "jsbsim":  # coopgvf sitl's kinematic test vehicles: no airspeed
                speeds.append(math.nan)
                continue
            v = system.vehicles[i]  # type: ignore[attr-defined]
            speeds.append(a.initial_speed if a.initial_speed is not None
                          else 0.5 * (v.v_min + v.v_max))
        return FlightSettings(
            [a.aircraft for a in self.agents], speeds,
            LocalFrame(origin.latitude, origin.longitude, origin.altitude), rate=control.rate,
            physics_rate=control.physics_rate, wind=env.wind, turbulence=env.turbulence,
            seed=env.seed,
            communication=self.communication.build() if self.communication is not None else None)

    def controller(self, agent: int, *, rate: float = 50.0) -> Controller:
        """The on-board :class:`~coopgvf.model.controller.Controller` of agent ``agent`` (numbered
        from 1) at ``rate`` Hz (:meth:`Controller.from_system` of :meth:`build_system`).

        Examples
        --------
        >>> from coopgvf.scenario import load_scenario
        >>> ctrl = load_scenario("paper-2d-unicycle").controller(1, rate=50.0)
        >>> ctrl.agent, ctrl.rate
        (1, 50.0)
        """
        from coopgvf.model.controller import Controller

        return Controller.from_system(self.build_system(), agent, rate=rate)

    @property
    def source_text(self) -> str:
        """This scenario as TOML (:func:`coopgvf.scenario.dump_scenario`), to store with results."""
        from coopgvf.scenario.dump import dump_scenario

        return dump_scenario(self)
