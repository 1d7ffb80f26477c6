"""The test vehicles of a scenario in ``coopgvf sitl``: one for each ``jsbsim``, ``integrator``
and ``unicycle`` agent, with its firmware's modes and guided timeout."""

from __future__ import annotations

import math

from coopgvf.engine.jsbsim_flight import make_aircraft
from coopgvf.errors import CoopGVFError
from coopgvf.flight.sitl.aircraft import TestVehicle
from coopgvf.flight.sitl.kinematic import KinematicVehicle

#: Default guided timeouts, s: ArduPilot's (``GUIDED_TIMEOUT``, ``GUID_TIMEOUT``) and PX4's
#: offboard loss timeout (``COM_OF_LOSS_T``).
ARDUPILOT_TIMEOUT, PX4_TIMEOUT = 3.0, 1.0
#: ``sitl --autopilot``: the firmware whose modes the kinematic test vehicles report.
AUTOPILOTS = ("ardupilot", "px4")
#: The agent models served as kinematic test vehicles.
KINEMATIC = ("integrator", "unicycle")


def vehicles_of(scenario, guided_timeout: float | None, armed: bool, agents=None,
                autopilot: str = "ardupilot") -> list:
    """The test vehicles of the scenario's ``jsbsim``, ``integrator`` and ``unicycle`` agents
    (``agents``: only those numbers); ``guided_timeout`` None is the firmware's default."""
    from coopgvf.flight.link import ARDUCOPTER, ARDUROVER, PX4
    from coopgvf.model.vehicles import IntegratorModel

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
                tv = TestVehicle(i + 1, plane, armed=armed, guided_timeout=(
                    ARDUPILOT_TIMEOUT if guided_timeout is None else guided_timeout))
                out.append(tv)
                m = models[i]  # DO_CHANGE_SPEED is accepted within the agent's airspeeds
                tv.speed_limits = (float(m.v_min),
                                   math.inf if m.v_max is None else float(m.v_max))
            elif a.model in KINEMATIC:
                rover = a.model == "unicycle"
                modes = PX4 if autopilot == "px4" else ARDUROVER if rover else ARDUCOPTER
                default = PX4_TIMEOUT if modes.px4 else ARDUPILOT_TIMEOUT
                out.append(KinematicVehicle(
                    i + 1, models[i], settings.origin, system.positions[i],
                    float(headings[i]) if headings is not None else math.nan, system.dim,
                    rate=settings.physics_rate, modes=modes, armed=armed,
                    guided_timeout=default if guided_timeout is None else guided_timeout))
    except BaseException:
        for tv in out:
            tv.close()
        raise
    if not out:
        raise CoopGVFError(f"scenario {scenario.name!r} has no agent to serve (model = "
                           "\"jsbsim\", \"integrator\" or \"unicycle\")")
    return out
