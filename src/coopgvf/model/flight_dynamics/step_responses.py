"""Step responses of the autopilot's loops on JSBSim: how the inner loops are tested and tuned.

:func:`step_response` trims an aircraft in level flight, holds the other two commands at
their trim and steps one of roll, climb rate or airspeed at ``t = 1`` s; :class:`StepMetrics`
measures the overshoot and the settling time into a band around the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft
from coopgvf.model.flight_dynamics.autopilot import Autopilot, AutopilotGains
from coopgvf.model.geodesy import LocalFrame

__all__ = ["LOOPS", "StepMetrics", "step_response"]

#: The loops that can be stepped, and the unit of their step.
LOOPS = {"roll": "rad", "climb_rate": "m/s", "airspeed": "m/s"}


@dataclass(frozen=True)
class StepMetrics:
    """``overshoot`` (fraction of the step beyond it), ``settling_time`` (s after the step
    until the response stays within ``band`` of the step; ``inf``: never) and ``final``
    (the response at the end, as the change from the trim)."""

    overshoot: float
    settling_time: float
    final: float
    band: float


def step_response(loop: str, amplitude: float, *, aircraft: str = "c172x",
                  airspeed: float = 42.0, altitude: float = 600.0, duration: float = 20.0,
                  band: float = 0.05, gains: AutopilotGains | None = None,
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], StepMetrics]:
    """Step one loop of the autopilot on a trimmed JSBSim aircraft.

    Parameters
    ----------
    loop : str
        ``"roll"`` (rad, JSBSim's sign: positive right wing down), ``"climb_rate"`` (m/s) or
        ``"airspeed"`` (m/s, a change from the trim).
    amplitude : float
        Size of the step, applied at ``t = 1`` s.
    aircraft, airspeed, altitude :
        The trimmed start (m/s, m above the ellipsoid).
    duration : float
        Seconds flown.
    band : float
        Settling band, a fraction of the step.

    Returns
    -------
    t, response : ndarray
        The time and the stepped quantity's change from its trim value.
    metrics : StepMetrics
    """
    if loop not in LOOPS:
        raise CoopGVFError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if not amplitude:
        raise CoopGVFError("amplitude must be non-zero")
    frame = LocalFrame(47.0, 8.0, 0.0)
    ts, ys = [], []
    with JSBSimAircraft(aircraft, frame, [0.0, 0.0, altitude], 0.0, airspeed) as plane:
        pilot = Autopilot(plane, gains)
        v0 = plane.trim_airspeed
        for k in range(round(duration / plane.dt) + 1):
            t = k * plane.dt
            state = plane.attitude()
            on = t >= 1.0
            roll = amplitude if on and loop == "roll" else 0.0
            climb = amplitude if on and loop == "climb_rate" else 0.0
            speed = v0 + (amplitude if on and loop == "airspeed" else 0.0)
            ts.append(t)
            ys.append({"roll": state[0], "climb_rate": state[6],
                       "airspeed": state[2] - v0}[loop])
            plane.controls(*pilot.update(state, roll, climb, speed))
            plane.step()
    t, y = np.array(ts), np.array(ys)
    after = t >= 1.0
    rel = y[after] / amplitude
    overshoot = max(0.0, float(rel.max()) - 1.0)
    outside = np.nonzero(np.abs(rel - 1.0) > band)[0]
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(rel) - 1:
        settle = float("inf")
    else:
        settle = float(t[after][outside[-1] + 1] - 1.0)
    return t, y, StepMetrics(overshoot, settle, float(y[-1]), band)
