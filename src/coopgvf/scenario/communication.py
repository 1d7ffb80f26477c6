"""The optional ``[communication]`` section: sampled, delayed, lossy exchange of theta, with
dropouts and topology switches (:mod:`coopgvf.engine.communication` runs it)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import AfterValidator, BeforeValidator, Field, model_validator

from coopgvf.errors import ScenarioError
from coopgvf.scenario.base import Model, in_section, show_value
from coopgvf.scenario.environment import guidance_tick
from coopgvf.scenario.values import (
    NonNegativeNumber,
    PositiveNumber,
    StrictInt,
    as_number,
    as_pair,
)

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.scenario.scenario import Scenario


def _rate(value: Any) -> float | str:
    if isinstance(value, str) and value.strip().lower() == "continuous":
        return "continuous"
    try:
        rate = as_number(value)
    except ValueError:
        raise ValueError(
            f"must be a number of Hz or \"continuous\", got {show_value(value)}"
        ) from None
    if not rate > 0:
        raise ValueError(f"must be > 0 Hz, or \"continuous\", got {show_value(value)}")
    return rate


def _probability(value: float) -> float:
    if not 0 <= value <= 1:
        raise ValueError(f"must be a probability between 0 and 1, got {show_value(value)}")
    return value


class DropoutSpec(Model):
    """Agent ``agent`` (numbered from 1) stops moving and broadcasting from ``leave`` (s) on,
    until ``rejoin`` (s; never if absent)."""

    agent: Annotated[int, Field(strict=True, ge=1)]
    leave: NonNegativeNumber
    rejoin: NonNegativeNumber | None = None

    @model_validator(mode="after")
    def _order(self) -> DropoutSpec:
        if self.rejoin is not None and not self.rejoin > self.leave:
            raise ValueError(
                f"rejoin = {self.rejoin:g} s must be after leave = {self.leave:g} s"
            )
        return self


class TopologySpec(Model):
    """From ``time`` (s) on, only ``edges`` (``[[i, j], ...]``, edges of ``[[edges]]``) are on."""

    time: NonNegativeNumber
    edges: list[Annotated[list[StrictInt], AfterValidator(as_pair)]]


class CommunicationSpec(Model):
    """Sampled, delayed, lossy exchange of theta (:mod:`coopgvf.engine.communication`)."""

    rate: Annotated[float | Literal["continuous"], BeforeValidator(_rate)]
    delay: NonNegativeNumber = 0.0
    jitter: NonNegativeNumber = 0.0
    loss: Annotated[float, BeforeValidator(as_number), AfterValidator(_probability)] = 0.0
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    estimator: Literal["extrapolate", "hold"] = "extrapolate"
    thetadot: Literal["guidance", "total"] = "guidance"
    timeout: PositiveNumber = 1.0
    stagger: Annotated[bool, Field(strict=True)] = False
    dropouts: list[DropoutSpec] = []  # noqa: RUF012  (pydantic copies it)
    topology: list[TopologySpec] = []  # noqa: RUF012  (pydantic copies it)

    def check(self, scenario: Scenario) -> None:
        """Checks against the rest of the scenario (solver, agents, edges)."""
        s = scenario.solver
        step = guidance_tick(scenario)  # JSBSim aircraft: the guidance ticks are the steps
        if step is None and s.method != "rk4":
            raise ScenarioError(
                f"solver.method: [communication] is a sampled process simulated with fixed "
                f"steps; set solver.method = \"rk4\" and solver.step (got {s.method!r})"
            )
        if self.rate == "continuous" and (self.delay or self.jitter or self.loss):
            raise ScenarioError(
                "communication.rate: continuous communication has no delay, jitter or loss; "
                "give a broadcast rate in Hz to model them"
            )
        if self.rate != "continuous" and 1.0 / self.rate > scenario.t_end:
            raise ScenarioError(
                f"communication.rate: the broadcast period 1/rate = {1.0 / self.rate:.6g} s is "
                f"longer than the run (t_end = {scenario.t_end:g} s), so the agents would "
                f"broadcast once, at t = 0; use rate >= {1.0 / scenario.t_end:.6g} Hz"
            )
        n = scenario.ring.agents if scenario.ring is not None else len(scenario.agents)
        for k, d in enumerate(self.dropouts):
            if d.agent > n:
                raise ScenarioError(
                    f"communication.dropouts.{k}.agent: there is no agent {d.agent}; agents "
                    f"are numbered 1..{n}"
                )
        times = [sw.time for sw in self.topology]
        for k in range(1, len(times)):
            if not times[k] > times[k - 1]:
                raise ScenarioError(
                    f"communication.topology.{k}.time: switch times must increase, got "
                    f"{times[k]:g} s after {times[k - 1]:g} s"
                )
        system = scenario.build_system()
        edges = set(system.formation.edges) if system.formation is not None else set()
        for k, sw in enumerate(self.topology):
            for i, j in sw.edges:
                if (i, j) not in edges and (j, i) not in edges:
                    raise ScenarioError(
                        f"communication.topology.{k}.edges: {i}-{j} is not one of the edges; "
                        "list it in [[edges]] (with its delta) and leave it out of the first "
                        "topology entry"
                    )
        with in_section("communication"):
            self.build().check(system, step or s.step)  # type: ignore[arg-type]

    def build(self):
        """The :class:`coopgvf.engine.communication.Communication` this section describes."""
        from coopgvf.engine.communication import Communication, Dropout, TopologySwitch

        return Communication(
            self.rate,
            self.delay,
            jitter=self.jitter,
            loss=self.loss,
            seed=self.seed,
            estimator=self.estimator,
            thetadot=self.thetadot,
            timeout=self.timeout,
            dropouts=[Dropout(d.agent, d.leave, d.rejoin) for d in self.dropouts],
            topology=[TopologySwitch(t.time, [tuple(e) for e in t.edges]) for t in self.topology],
            stagger=self.stagger,
        )
