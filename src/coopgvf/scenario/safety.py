"""``[safety]``: the volume real vehicles flown by ``coopgvf fly`` must stay in."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from coopgvf.scenario.base import Model
from coopgvf.scenario.values import Number, PositiveNumber


class SafetySpec(Model):
    """A cylinder around the origin of {I}: a vehicle leaving it is sent the ``action`` mode
    and no more guidance (``coopgvf fly``).

    Examples
    --------
    >>> fence = SafetySpec(radius=2000.0, altitude_min=100.0, altitude_max=1000.0)
    >>> fence.breach([0.0, 0.0, 600.0])
    ''
    >>> fence.breach([1500.0, 1500.0, 600.0])
    'left the 2000 m radius (2121 m from the origin)'
    """

    radius: PositiveNumber = Field(
        description="m. Horizontal distance from the origin of {I} the vehicles must stay "
        "within.")
    altitude_min: Number = Field(
        -math.inf, description="m. Lowest height allowed, z in {I} (above the origin).")
    altitude_max: Number = Field(
        math.inf, description="m. Highest height allowed, z in {I} (above the origin).")
    action: Literal["rtl", "loiter"] = Field(
        "rtl", description="Mode requested from a vehicle that leaves the volume: return to "
        "launch or loiter where it is.")

    @model_validator(mode="after")
    def _band(self) -> SafetySpec:
        if not self.altitude_min < self.altitude_max:
            raise ValueError(f"altitude_min ({self.altitude_min:g}) must be below altitude_max "
                             f"({self.altitude_max:g})")
        return self

    def breach(self, position) -> str:
        """Why ``position`` (x, y, z in {I}, m) is outside the volume; ``""`` inside."""
        x, y, z = (float(c) for c in position[:3])
        r = math.hypot(x, y)
        if r > self.radius:
            return f"left the {self.radius:g} m radius ({r:.0f} m from the origin)"
        if not self.altitude_min <= z <= self.altitude_max:
            return (f"left the altitude band [{self.altitude_min:g}, {self.altitude_max:g}] m "
                    f"(z = {z:.1f} m)")
        return ""
