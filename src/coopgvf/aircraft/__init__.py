"""Real flight dynamics: the guidance flies JSBSim's 6-DoF aircraft through an autopilot.

- :mod:`.geodesy`: ``{I}`` as the East-North-Up frame at a WGS84 origin (pymap3d);
- :mod:`.jsbsim_model`: one silent, trimmed JSBSim aircraft and what it measures;
- :mod:`.autopilot`: the inner loops (roll, climb rate, airspeed, sideslip);
- :mod:`.wind`: the aircraft's own wind estimate and the wind triangle;
- :mod:`.loop`: the fixed-rate loop of on-board :class:`~coopgvf.controller.Controller`\\ s.

See docs/real-dynamics.md.
"""

from coopgvf.aircraft.autopilot import Autopilot, AutopilotGains
from coopgvf.aircraft.geodesy import LocalFrame
from coopgvf.aircraft.jsbsim_model import JSBSimAircraft, Measurement, available_aircraft
from coopgvf.aircraft.loop import FlightSettings, fly, fly_with_log
from coopgvf.aircraft.wind import WindEstimator, air_commands, command_in_wind

__all__ = [
    "Autopilot",
    "AutopilotGains",
    "FlightSettings",
    "JSBSimAircraft",
    "LocalFrame",
    "Measurement",
    "WindEstimator",
    "air_commands",
    "available_aircraft",
    "command_in_wind",
    "fly",
    "fly_with_log",
]
