"""The parameters of a ``coopgvf sitl`` test vehicle: the few its rules read, with their
firmware's names and defaults, settable per vehicle (``sitl --param AGENT:NAME=VALUE``) and
read or set over the link (``PARAM_REQUEST_LIST``, ``PARAM_REQUEST_READ``, ``PARAM_SET``, each
answered with ``PARAM_VALUE``).

The defaults are those of the firmwares' parameter tables (ArduPlane ``Parameters.cpp`` and
``AP_Arming``/``GCS`` groups, ArduRover ``Parameters.cpp``, PX4 ``commander_params.c``); an
aircraft's airspeeds (``AIRSPEED_MIN``, ``AIRSPEED_CRUISE``, ``AIRSPEED_MAX``) are set from its
agent's airframe (``v_min``, the trim airspeed, ``v_max``) as an airframe's parameter file sets
them: ArduPlane's own defaults (9, 22 and 22 m/s) are those of a small model aircraft.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopgvf.errors import CoopGVFError

__all__ = ["PARAMETERS", "Param", "ParamStore", "parse_param_option"]


@dataclass(frozen=True)
class Param:
    """One parameter: its default, its range and what it means."""

    default: float
    lo: float
    hi: float
    integer: bool
    meaning: str


#: The parameters each firmware's test vehicles model, by firmware (``Modes.firmware``).
PARAMETERS: dict[str, dict[str, Param]] = {
    "ArduPlane": {
        "AIRSPEED_MIN": Param(9.0, 5.0, 100.0, False, "lowest airspeed DO_CHANGE_SPEED sets"),
        "AIRSPEED_CRUISE": Param(22.0, 5.0, 100.0, False, "airspeed demand at GUIDED entry"),
        "AIRSPEED_MAX": Param(22.0, 5.0, 100.0, False, "highest airspeed DO_CHANGE_SPEED sets"),
        "TRIM_THROTTLE": Param(45.0, 0.0, 100.0, True, "cruise throttle, %; a SET_ATTITUDE_TARGET "
                               "thrust is used only if it is > 1"),
        "ROLL_LIMIT_DEG": Param(45.0, 0.0, 90.0, False, "largest roll held, degrees"),
        "PTCH_LIM_MAX_DEG": Param(20.0, 0.0, 90.0, False, "largest pitch held, degrees"),
        "PTCH_LIM_MIN_DEG": Param(-25.0, -90.0, 0.0, False, "lowest pitch held, degrees"),
        "GUIDED_TIMEOUT": Param(3.0, 0.1, 60.0, False, "an attitude target older than this is "
                                "dropped, s"),
        "WP_LOITER_RAD": Param(60.0, 1.0, 32767.0, False, "radius of the loiter, m"),
        "FS_GCS_ENABL": Param(0.0, 0.0, 2.0, True, "GCS failsafe on missing HEARTBEATs"),
        "FS_LONG_TIMEOUT": Param(5.0, 1.0, 300.0, False, "GCS silence before the failsafe, s"),
        "SYSID_MYGCS": Param(255.0, 1.0, 255.0, True, "system id whose HEARTBEAT counts as the "
                             "ground station's"),
    },
    "ArduRover": {
        "GUID_TIMEOUT": Param(3.0, 0.1, 60.0, False, "no setpoint for this long: stop, s"),
        "FS_GCS_ENABLE": Param(0.0, 0.0, 2.0, True, "GCS failsafe on missing HEARTBEATs"),
        "SYSID_MYGCS": Param(255.0, 1.0, 255.0, True, "ground station's system id"),
    },
    "ArduCopter": {
        "GUID_TIMEOUT": Param(3.0, 0.1, 60.0, False, "no setpoint for this long: stop, s"),
        "FS_GCS_ENABLE": Param(0.0, 0.0, 7.0, True, "GCS failsafe on missing HEARTBEATs"),
        "SYSID_MYGCS": Param(255.0, 1.0, 255.0, True, "ground station's system id"),
    },
    "PX4": {
        "COM_OF_LOSS_T": Param(1.0, 0.0, 60.0, False, "no setpoint this long: leave OFFBOARD"),
        "COM_OBL_RC_ACT": Param(0.0, 0.0, 7.0, True, "action on offboard loss (0: POSCTL)"),
    },
}


class ParamStore:
    """The parameters of one vehicle (the firmware's names, defaults and ranges)."""

    def __init__(self, firmware: str, sysid: int):
        self.table = PARAMETERS[firmware]
        self.sysid = sysid
        self.values = {name: p.default for name, p in self.table.items()}

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def names(self) -> list[str]:
        """The names in the order of their index (``param_index``)."""
        return list(self.values)

    def fault(self, name: str, value: float) -> str:
        """Why ``name = value`` may not be set ("" if it may)."""
        p = self.table.get(name)
        if p is None:
            return (f"vehicle {self.sysid} has no parameter {name!r} (it models "
                    f"{', '.join(self.table)})")
        if not (math.isfinite(value) and p.lo <= value <= p.hi) or (
                p.integer and value != round(value)):
            kind = "an integer" if p.integer else "a number"
            return f"parameter {name} must be {kind} in [{p.lo:g}, {p.hi:g}], got {value!r}"
        return ""

    def set(self, name: str, value: float) -> None:
        """Set ``name``; a one-line :class:`CoopGVFError` if it may not be."""
        why = self.fault(name, value)
        if why:
            raise CoopGVFError(why)
        self.values[name] = float(value)


def parse_param_option(item: str) -> tuple[int, str, float]:
    """``(agent, NAME, value)`` of a ``--param AGENT:NAME=VALUE``.

    Examples
    --------
    >>> parse_param_option("2:AIRSPEED_MIN=20")
    (2, 'AIRSPEED_MIN', 20.0)
    """
    try:
        agent, rest = item.split(":", 1)
        name, value = rest.split("=", 1)
        out = (int(agent), name.strip().upper(), float(value))
    except ValueError:
        raise CoopGVFError(f"--param: expected AGENT:NAME=VALUE (e.g. 2:AIRSPEED_MIN=20), got "
                           f"{item!r}") from None
    if not math.isfinite(out[2]):
        raise CoopGVFError(f"--param {item}: the value must be finite")
    return out
