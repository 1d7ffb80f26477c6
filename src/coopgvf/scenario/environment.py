"""The sections of a flight on JSBSim: ``[control]``, ``[environment]`` and ``[origin]``, and
the checks of ``model = "jsbsim"`` agents (:mod:`coopgvf.model.flight_dynamics`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field

from coopgvf.base.limits import MAX_STORED_NUMBERS
from coopgvf.errors import ScenarioError
from coopgvf.scenario.base import Model, check_length, key_path
from coopgvf.scenario.values import Number, PositiveNumber, Vector

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.scenario.scenario import Scenario


#: The highest JSBSim rate a flight may ask for, Hz.
MAX_PHYSICS_RATE = 10_000.0


class ControlSpec(Model):
    """The on-board loop of JSBSim aircraft."""

    rate: PositiveNumber = Field(
        50.0, description="Hz. Guidance rate: each aircraft's controller runs at this rate and "
        "its command is held until the next tick.")
    physics_rate: PositiveNumber = Field(
        120.0, description="Hz. JSBSim's integration rate (the autopilot runs at it too); at "
        "least the guidance rate.")


class EnvironmentSpec(Model):
    """The air the aircraft fly in (JSBSim agents)."""

    wind: Vector = Field(
        [0.0, 0.0, 0.0], description="m/s. Steady wind, the air's velocity in {I} "
        "[east, north, up]; its horizontal speed must stay below every agent's v_min.")
    turbulence: Literal["none", "light", "moderate", "severe"] = Field(
        "none", description="JSBSim's MIL-F-8785C (Dryden) turbulence at the standard's light, "
        "moderate or severe intensity.")
    seed: Annotated[int, Field(strict=True, ge=0)] = Field(
        0, description="Seed of the turbulence (agent i uses seed + i).")


class OriginSpec(Model):
    """The geodetic origin of {I} (x east, y north, z up)."""

    latitude: Number = Field(47.0, description="deg, WGS84 geodetic latitude.")
    longitude: Number = Field(8.0, description="deg, WGS84 longitude.")
    altitude: Number = Field(
        500.0, description="m, height above the WGS84 ellipsoid (JSBSim's sea level; not above "
        "mean sea level).")


def uses_jsbsim(scenario: Scenario) -> bool:
    """True when the scenario's agents are flown on JSBSim."""
    return any(a.model == "jsbsim" for a in scenario.agents)


def guidance_tick(scenario: Scenario) -> float | None:
    """The period of the guidance loop (``1 / control.rate``, s) of a scenario flown on
    JSBSim, whose ``[communication]`` runs at those ticks; None for the other scenarios."""
    if not uses_jsbsim(scenario):
        return None
    control = scenario.control if scenario.control is not None else ControlSpec()
    return 1.0 / control.rate


def check_jsbsim(scenario: Scenario) -> None:
    """Refuse what a JSBSim flight cannot do, with the key and the value."""
    agents = scenario.agents
    jsb = [a.model == "jsbsim" for a in agents]
    if scenario.environment is not None:
        check_length(scenario.environment.wind, 3, "environment.wind", 3)
    if not any(jsb):
        kinematic = bool(agents) and all(a.model == "fixed-wing" for a in agents)
        for section in ("control", "environment", "origin"):
            if getattr(scenario, section) is None:
                continue
            if section == "environment" and kinematic:  # the kinematic fixed-wing's wind
                env = scenario.environment
                if env.turbulence != "none":
                    raise ScenarioError(
                        f"environment.turbulence: {env.turbulence!r} needs model = \"jsbsim\" "
                        "agents (JSBSim's turbulence); the kinematic fixed-wing flies in a "
                        "steady wind only"
                    )
                _check_wind(scenario, env.wind)
                continue
            raise ScenarioError(
                f"{section}: [{section}] applies to model = \"jsbsim\" agents only"
                + (" (and to scenarios whose agents are all model = \"fixed-wing\")"
                   if section == "environment" else "") + "; remove it or fly the agents on "
                "JSBSim"
            )
        return
    if not all(jsb):
        k = jsb.index(False)
        raise ScenarioError(
            f"{key_path('agents', k, 'model')}: a scenario flies all its agents on JSBSim or "
            f"none; agent {k + 1} has model {agents[k].model!r}"
        )
    from coopgvf.model.flight_dynamics.airframe import available_aircraft

    names = available_aircraft()
    wind = scenario.environment.wind if scenario.environment is not None else [0.0, 0.0, 0.0]
    control = scenario.control if scenario.control is not None else ControlSpec()
    if control.physics_rate < control.rate:
        raise ScenarioError(
            f"control.physics_rate: {control.physics_rate:g} Hz is below the guidance rate "
            f"control.rate = {control.rate:g} Hz"
        )
    if control.physics_rate > MAX_PHYSICS_RATE:
        raise ScenarioError(
            f"control.physics_rate: {control.physics_rate:g} Hz is above the "
            f"{MAX_PHYSICS_RATE:g} Hz a flight may ask (JSBSim's default is 120 Hz)"
        )
    _check_origin(scenario)
    _check_ticks(scenario, control)
    _check_wind(scenario, wind)
    if scenario.communication is not None:
        _check_communication(scenario.communication, control)
    for k, a in enumerate(agents):
        if a.aircraft not in names:
            raise ScenarioError(
                f"{key_path('agents', k, 'aircraft')}: unknown JSBSim aircraft {a.aircraft!r}; "
                f"the installed jsbsim ships: {', '.join(names)}"
            )
        vehicle = a.vehicle()
        v0 = a.initial_speed
        if v0 is not None and not vehicle.v_min <= v0 <= vehicle.v_max:
            raise ScenarioError(
                f"{key_path('agents', k, 'initial_speed')}: {v0:g} m/s is outside "
                f"[v_min, v_max] = [{vehicle.v_min:g}, {vehicle.v_max:g}] m/s"
            )


def _check_origin(scenario: Scenario) -> None:
    """The origin's rules are the local frame's (:class:`~coopgvf.model.geodesy.LocalFrame`)."""
    from coopgvf.errors import CoopGVFError
    from coopgvf.model.geodesy import LocalFrame

    origin = scenario.origin if scenario.origin is not None else OriginSpec()
    try:
        LocalFrame(origin.latitude, origin.longitude, origin.altitude)
    except CoopGVFError as err:
        raise ScenarioError(str(err)) from None


def _check_ticks(scenario: Scenario, control: ControlSpec) -> None:
    """The target's state at every guidance tick is computed before the flight (three
    arrays of its state per tick): refuse a number of ticks beyond the memory budget."""
    ticks = math.floor(scenario.t_end * control.rate) + 1
    m = scenario.build_system().kinematics.state_size
    if ticks * 3 * m > MAX_STORED_NUMBERS:
        raise ScenarioError(
            f"control.rate: {control.rate:g} Hz over t_end = {scenario.t_end:g} s is {ticks} "
            f"guidance ticks, whose target states ({3 * m} numbers a tick) exceed the memory "
            f"budget of {MAX_STORED_NUMBERS} numbers; lower the rate or shorten the flight"
        )


def _check_communication(comm, control: ControlSpec) -> None:
    """``[communication]`` with JSBSim agents runs at the guidance ticks, without dropouts."""
    if comm.dropouts:
        raise ScenarioError(
            "communication.dropouts: a dropout freezes an agent in place, which an aircraft "
            "in flight cannot do; remove the dropouts (a radio that falls silent is a "
            "topology switch that removes its edges)"
        )
    if comm.rate == "continuous":
        return
    ratio = control.rate / comm.rate
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ScenarioError(
            f"communication.rate: JSBSim aircraft broadcast at guidance ticks, so the "
            f"broadcast period 1/rate = {1.0 / comm.rate:.6g} s must be a whole number of "
            f"ticks of 1/control.rate = {1.0 / control.rate:.6g} s (rate = {comm.rate:g} Hz, "
            f"control.rate = {control.rate:g} Hz)"
        )


def _check_wind(scenario: Scenario, wind: list[float]) -> None:
    """A wind at least as fast as an agent's least airspeed is refused."""
    w_h = math.hypot(wind[0], wind[1])
    for k, a in enumerate(scenario.agents):
        v_min = a.vehicle().v_min
        if w_h >= v_min:
            raise ScenarioError(
                f"environment.wind: a horizontal wind of {w_h:g} m/s is not below "
                f"{key_path('agents', k, 'v_min')} = {v_min:g} m/s: the aircraft could not "
                "keep its course against it"
            )


def kinematic_twin(scenario: Scenario) -> Scenario:
    """The same scenario with its JSBSim agents as kinematic ``fixed-wing`` agents (same
    limits, positions, headings and ``theta``, the same steady wind; the JSBSim-only keys,
    sections and the turbulence dropped): what the ideal fixed-wing makes of the problem.

    Examples
    --------
    >>> from coopgvf.scenario import load_scenario
    >>> twin = kinematic_twin(load_scenario("escort-c172"))
    >>> {a.model for a in twin.agents}, twin.control is None
    ({'fixed-wing'}, True)
    """
    data = scenario.model_dump(exclude_none=True)
    for key in ("control", "origin"):
        data.pop(key, None)
    if "environment" in data:  # the steady wind; turbulence is JSBSim's alone
        data["environment"]["turbulence"] = "none"
    for agent in data["agents"]:
        if agent.get("model") == "jsbsim":
            agent["model"] = "fixed-wing"
            agent.pop("aircraft", None)
            agent.pop("initial_speed", None)
    data["name"] = f"{scenario.name}-kinematic"
    return type(scenario).model_validate(data)
