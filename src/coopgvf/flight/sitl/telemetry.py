"""The messages a ``coopgvf sitl`` test vehicle sends: an aircraft's position, attitude and
airspeed as JSBSim has them, and the ``HEARTBEAT`` of any test vehicle."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from coopgvf.model.geodesy import LocalFrame

if TYPE_CHECKING:
    from coopgvf.flight.sitl.aircraft import TestVehicle


def wrap(a: float) -> float:
    """The angle ``a`` in ``[-pi, pi)``."""
    return (a + math.pi) % (2 * math.pi) - math.pi


_FT = 0.3048


def telemetry(mav, tv: TestVehicle, frame: LocalFrame, wanted) -> list[Any]:
    """JSBSim's own geodetic position (its sea level is the WGS84 ellipsoid) and local NED
    velocity, attitude and true airspeed, as the MAVLink messages named in ``wanted``."""
    p = tv.plane
    ms = round(p.t * 1000)
    lat, lon, alt = p["position/lat-geod-deg"], p["position/long-gc-deg"], \
        p["position/h-sl-meters"]
    n, e, d = (p[f"velocities/v-{k}-fps"] * _FT for k in ("north", "east", "down"))
    yaw = p["attitude/psi-rad"]  # NED yaw: from north, clockwise, [0, 2 pi)
    hdg = round(math.degrees(yaw) * 100) % 36000
    out = []
    if "GLOBAL_POSITION_INT" in wanted:
        out.append(mav.global_position_int_encode(
            ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - frame.altitude) * 1000), round(n * 100), round(e * 100),
            round(d * 100), hdg))
    if "ATTITUDE" in wanted:
        out.append(mav.attitude_encode(ms, p["attitude/phi-rad"], p["attitude/theta-rad"],
                                       wrap(yaw), p["velocities/p-rad_sec"],
                                       p["velocities/q-rad_sec"], p["velocities/r-rad_sec"]))
    if "VFR_HUD" in wanted:
        out.append(mav.vfr_hud_encode(p["velocities/vt-fps"] * _FT, math.hypot(n, e),
                                      round(math.degrees(yaw)) % 360,
                                      round(100 * p["fcs/throttle-cmd-norm"]), alt, -d))
    return out


def heartbeat(ml, mav, tv, mav_type: int, autopilot: int):
    base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if tv.armed:
        base |= ml.MAV_MODE_FLAG_SAFETY_ARMED
    if tv.mode == tv.modes.guided:
        base |= ml.MAV_MODE_FLAG_GUIDED_ENABLED
    return mav.heartbeat_encode(mav_type, autopilot, base, tv.modes.numbers[tv.mode],
                                ml.MAV_STATE_ACTIVE)
