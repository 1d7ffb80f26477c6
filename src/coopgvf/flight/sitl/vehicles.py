"""The test vehicles of a scenario in ``coopgvf sitl``: one for each ``jsbsim``, ``integrator``
and ``unicycle`` agent, with its firmware's modes and guided timeout."""

from __future__ import annotations

import math

from coopgvf.engine.jsbsim_flight import make_aircraft
from coopgvf.errors import CoopGVFError
from coopgvf.flight.sitl.aircraft import TestVehicle
from coopgvf.flight.sitl.kinematic import KinematicVehicle
from coopgvf.flight.sitl.params import ParamStore

#: Default guided timeouts, s: ArduPilot's (``GUIDED_TIMEOUT``, ``GUID_TIMEOUT``) and PX4's
#: offboard loss timeout (``COM_OF_LOSS_T``).
ARDUPILOT_TIMEOUT, PX4_TIMEOUT = 3.0, 1.0
#: ``sitl --autopilot``: the firmware whose modes the kinematic test vehicles report.
AUTOPILOTS = ("ardupilot", "px4")
#: The agent models served as kinematic test vehicles.
KINEMATIC = ("integrator", "unicycle")


def vehicles_of(scenario, guided_timeout: float | None, armed: bool, agents=None,
                autopilot: str = "ardupilot", params=None, ideal: bool = False) -> list:
    """The test vehicles of the scenario's ``jsbsim``, ``integrator`` and ``unicycle`` agents
    (``agents``: only those numbers); ``guided_timeout`` None is the firmware's default;
    ``params``: ``(agent, NAME, value)`` set on those vehicles (after the airframe's
    airspeeds); ``ideal``: the idealised aircraft."""
    from coopgvf.flight.link import ARDUCOPTER, ARDUROVER, PX4
    from coopgvf.model.vehicles import IntegratorModel

    def firmware(a) -> str:
        if a.model == "jsbsim":
            return "ArduPlane"
        if autopilot == "px4":
            return "PX4"
        return "ArduRover" if a.model == "unicycle" else "ArduCopter"

    served = {i + 1: firmware(a) for i, a in enumerate(scenario.agents)
              if (agents is None or i + 1 in agents) and a.model in ("jsbsim", *KINEMATIC)}
    for agent, name, value in params or ():  # checked before any aircraft is built
        if agent not in served:
            raise CoopGVFError(f"--param {agent}:{name}={value:g}: agent {agent} is not "
                               f"served (served: {', '.join(map(str, served))})")
        why = ParamStore(served[agent], agent).fault(name, value)
        if why:
            raise CoopGVFError(f"--param {agent}:{name}={value:g}: {why}")
    system = scenario.build_system()
    settings = scenario.flight_settings()
    models = getattr(system, "vehicles", None) or [IntegratorModel()] * system.n_agents
    headings = getattr(system, "headings", None)
    out: list = []
    try:
        for i, a in enumerate(scenario.agents):
            if agents is not None and i + 1 not in agents:
                continue
            if a.model == "jsbsim":
                plane = make_aircraft(system, settings, i)
                tv = TestVehicle(i + 1, plane, armed=armed, ideal=ideal, guided_timeout=(
                    ARDUPILOT_TIMEOUT if guided_timeout is None else guided_timeout))
                out.append(tv)
                m = models[i]  # the airframe's airspeeds, as its parameter file sets them
                v_max = float(m.v_max) if m.v_max is not None else 2 * plane.trim_airspeed
                for name, value in (("AIRSPEED_MIN", m.v_min), ("AIRSPEED_MAX", v_max),
                                    ("AIRSPEED_CRUISE", plane.trim_airspeed)):
                    spec = tv.params.table[name]  # within the parameter's range
                    tv.params.set(name, min(max(round(float(value), 1), spec.lo), spec.hi))
            elif a.model in KINEMATIC:
                rover = a.model == "unicycle"
                modes = PX4 if autopilot == "px4" else ARDUROVER if rover else ARDUCOPTER
                default = PX4_TIMEOUT if modes.px4 else ARDUPILOT_TIMEOUT
                out.append(KinematicVehicle(
                    i + 1, models[i], settings.origin, system.positions[i],
                    float(headings[i]) if headings is not None else math.nan, system.dim,
                    rate=settings.physics_rate, modes=modes, armed=armed,
                    guided_timeout=default if guided_timeout is None else guided_timeout))
                kv = out[-1]
                kv.params = ParamStore(modes.firmware, i + 1)
                name = "COM_OF_LOSS_T" if modes.px4 else "GUID_TIMEOUT"
                kv.params.set(name, kv.guided_timeout)
        by_agent = {tv.sysid: tv for tv in out}
        for agent, name, value in params or ():
            tv = by_agent[agent]
            tv.params.set(name, value)
            if name in ("GUID_TIMEOUT", "COM_OF_LOSS_T"):
                tv.guided_timeout = tv.params[name]
    except BaseException:
        for tv in out:
            tv.close()
        raise
    if not out:
        raise CoopGVFError(f"scenario {scenario.name!r} has no agent to serve (model = "
                           "\"jsbsim\", \"integrator\" or \"unicycle\")")
    return out
