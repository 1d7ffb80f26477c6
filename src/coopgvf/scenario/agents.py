"""The agents of a scenario: ``[[agents]]`` (with their vehicle keys), ``[[edges]]`` and the
generated ``[ring]``."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, Field, model_validator

from coopgvf.base.limits import MAX_AGENTS
from coopgvf.scenario.base import Model
from coopgvf.scenario.values import (
    NonNegativeNumber,
    Number,
    PositiveNumber,
    StrictInt,
    Vector,
    as_pair,
)

#: The vehicle keys of ``[[agents]]`` each ``model`` accepts (:mod:`coopgvf.model.vehicles`).
AGENT_MODEL_KEYS: dict[str, tuple[str, ...]] = {
    "integrator": ("v_max", "grace"),
    "unicycle": ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "grace"),
    "fixed-wing": ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "bank_max",
                   "climb_rate_max", "grace"),
    # a JSBSim aircraft: the guidance is the fixed-wing's, the flight JSBSim's
    # (coopgvf.engine.jsbsim_flight)
    "jsbsim": ("aircraft", "heading", "initial_speed", "v_min", "v_max", "turn_rate_max",
               "k_psi", "bank_max", "climb_rate_max", "grace"),
}
_VEHICLE_KEYS = ("heading", "speed", "v_min", "v_max", "turn_rate_max", "k_psi", "bank_max",
                 "climb_rate_max", "grace", "aircraft", "initial_speed")


class AgentSpec(Model):
    """One agent; ``model`` and the keys after it describe a vehicle
    (:mod:`coopgvf.model.vehicles`)."""

    position: Vector
    theta: Number = 0.0
    model: Literal["integrator", "unicycle", "fixed-wing", "jsbsim"] = Field(
        "integrator",
        description="`integrator` (the paper's `I Xdot = u`), `unicycle` (rover or boat, 2-D: "
        "heading, speed range, turn limit), `fixed-wing` (3-D: airspeed range, course, "
        "climb-rate and bank limits) or `jsbsim` (3-D: a JSBSim 6-DoF aircraft flown by the "
        "fixed-wing's guidance through an autopilot). Keys that do not apply to the model are "
        "refused.",
    )
    heading: Number | None = Field(
        None, description="rad. Initial heading (unicycle) or course (fixed-wing), from the "
        "inertial x axis, counter-clockwise; along the field's direction at t = 0 when not "
        "given.")
    speed: PositiveNumber | None = Field(
        None, description="m/s. A constant speed (airspeed) instead of a commanded one; "
        "`thetadot` is then scaled by `speed / |u|`. Within [v_min, v_max].")
    v_min: NonNegativeNumber | None = Field(
        None, description="m/s. Least commanded speed: 0 for a unicycle, 12 for a fixed-wing "
        "when not given (a fixed-wing needs v_min > 0).")
    v_max: PositiveNumber | None = Field(
        None, description="m/s. Largest speed: unlimited for an integrator or a unicycle, 25 "
        "for a fixed-wing when not given.")
    turn_rate_max: PositiveNumber | None = Field(
        None, description="rad/s. Largest turn rate `|omega|` (unlimited when not given; a "
        "fixed-wing is also limited by its bank).")
    k_psi: PositiveNumber | None = Field(
        None, description="1/s. Gain of the heading error (5 for a unicycle, 1 for a "
        "fixed-wing when not given).")
    bank_max: PositiveNumber | None = Field(
        None, description="rad. Bank limit of a fixed-wing (below pi/2; pi/4 when not given): "
        "the turn rate stays within `g0 tan(bank_max) / V`.")
    climb_rate_max: PositiveNumber | None = Field(
        None, description="m/s. Largest climb or sink rate of a fixed-wing (only its airspeed "
        "when not given).")
    aircraft: str | None = Field(
        None, description="JSBSim model (`jsbsim` agents; required), any aircraft shipped with "
        "jsbsim, e.g. `c172x`.")
    initial_speed: PositiveNumber | None = Field(
        None, description="m/s. Trimmed airspeed at the start (`jsbsim` agents; the middle of "
        "[v_min, v_max] when not given).")
    system_id: Annotated[int, Field(strict=True, ge=1, le=255)] | None = Field(
        None, description="MAVLink system id of the vehicle `coopgvf fly` guides as this agent "
        "(the agent's number when not given).")
    grace: NonNegativeNumber | None = Field(
        None, description="s. How long a demand may stay beyond a limit before the run is "
        "reported infeasible (1 s when not given).")

    @model_validator(mode="after")
    def _keys_of_the_model(self) -> AgentSpec:
        allowed = AGENT_MODEL_KEYS[self.model]
        wrong = [k for k in _VEHICLE_KEYS if getattr(self, k) is not None and k not in allowed]
        if wrong:
            raise ValueError(
                f"{', '.join(wrong)}: not a key of model = {self.model!r} (its keys: "
                f"{', '.join(allowed)})"
            )
        if self.model == "jsbsim" and self.aircraft is None:
            raise ValueError('model = "jsbsim" needs an aircraft, e.g. aircraft = "c172x"')
        return self

    @property
    def plain(self) -> bool:
        """True for the paper's unlimited integrator."""
        return self.model == "integrator" and self.v_max is None

    def vehicle(self):
        """The :class:`coopgvf.model.vehicles.VehicleModel` of this agent."""
        from coopgvf.model.vehicles import MODELS

        own = ("heading", "aircraft", "initial_speed")  # not keys of the kinematic model
        given = {k: getattr(self, k) for k in AGENT_MODEL_KEYS[self.model]
                 if k not in own and getattr(self, k) is not None}
        if self.model == "jsbsim":  # guided as a fixed-wing
            return MODELS["fixed-wing"](**given)
        return MODELS[self.model](**given)


class EdgeSpec(Model):
    """A link between agents ``between = [i, j]`` (numbered from 1) with offset ``delta``."""

    between: Annotated[list[StrictInt], AfterValidator(as_pair)]
    delta: Number = 0.0
    weight: PositiveNumber = 1.0


class RingSpec(Model):
    """Generate agents at seeded random positions and a ring graph spreading them evenly."""

    agents: Annotated[int, Field(strict=True, ge=1, le=MAX_AGENTS)] = 12
    seed: Annotated[int, Field(strict=True, ge=0)] = 0
    radius: PositiveNumber = 3.0
    theta: Number = 0.0


def ring_positions(ring: RingSpec, center: np.ndarray) -> np.ndarray:
    """Seeded positions uniform in the disk (2-D) or ball (3-D) of ``ring.radius``."""
    rng = np.random.default_rng(ring.seed)
    dim = len(center)
    direction = rng.standard_normal((ring.agents, dim))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    radius = ring.radius * rng.random(ring.agents) ** (1.0 / dim)
    return center + radius[:, None] * direction
