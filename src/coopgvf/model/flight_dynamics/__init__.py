"""Real flight dynamics: JSBSim's 6-DoF aircraft, its autopilot and its air data (the model layer).

- :mod:`.airframe`: one silent, trimmed JSBSim aircraft and what it measures;
- :mod:`.autopilot`: the inner loops (roll, climb rate, airspeed, sideslip);
- :mod:`.air_data`: the aircraft's own wind estimate and the commands an autopilot is given in it;
- :mod:`.step_responses`: step responses of the autopilot's loops (how they are tested and tuned).

The fixed-rate loop that flies them under the guidance is the engine's
(:mod:`coopgvf.engine.jsbsim_flight`); the local East-North-Up frame is
:mod:`coopgvf.model.geodesy`. See docs/real-dynamics.md.
"""

from coopgvf.model.flight_dynamics.air_data import WindEstimator, air_commands, command_in_wind
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft, Measurement, available_aircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot, AutopilotGains

__all__ = [
    "Autopilot",
    "AutopilotGains",
    "JSBSimAircraft",
    "Measurement",
    "WindEstimator",
    "air_commands",
    "available_aircraft",
    "command_in_wind",
]
