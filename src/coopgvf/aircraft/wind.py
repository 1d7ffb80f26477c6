"""The wind an aircraft can estimate from its own sensors, and the wind triangle.

Estimate: the ground velocity (GNSS) minus the air velocity made from the true airspeed and
the heading (compass), horizontally::

    V_air,h = sqrt(V^2 - hdot^2)                        (no vertical wind assumed)
    w_raw   = v_ground,h - V_air,h (cos psi, sin psi)   (psi the heading, from east, CCW)
    w       = w + (w_raw - w) dt / tau                  (first-order filter, tau seconds)

It neglects the sideslip and the vertical wind (a few tenths of a metre per second for a
coordinated aircraft); the simulator's true wind is never read by the guidance.

The wind triangle turns the guidance's ground velocity into air-relative commands::

    a        = V_g,d (cos chi, sin chi) - w             air velocity that gives it
    V_c      = sqrt(|a|^2 + hdot_c^2)                   airspeed command
    phi_c    = atan(chidot_c V_g / (g0 cos(chi - psi))) roll for the course rate

the last from the course kinematics of a coordinated turn in a steady wind, ``chidot = g0
tan(phi) cos(chi - psi) / V_g`` (Beard and McLain, *Small Unmanned Aircraft*, 2012,
eq. 9.15); in calm air (``chi = psi``, ``V_g = V``) both reduce to the fixed-wing's
``V = V_c`` and ``phi = atan(V omega / g0)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["WindEstimator", "air_commands"]


class WindEstimator:
    """First-order filtered horizontal wind estimate (east, north; up is taken as 0).

    Parameters
    ----------
    tau : float
        Time constant of the filter, s.

    Examples
    --------
    >>> est = WindEstimator(tau=1.0)
    >>> w = est.update(np.array([30.0, 5.0, 0.0]), 30.0, 0.0, 0.02)
    >>> [round(float(c), 6) for c in w]
    [0.0, 5.0, 0.0]
    """

    def __init__(self, tau: float = 5.0):
        self.tau = float(tau)
        self.wind: NDArray[np.float64] | None = None

    def update(self, ground_velocity: NDArray[np.float64], airspeed: float, heading: float,
               dt: float) -> NDArray[np.float64]:
        """Take one measurement; return the filtered estimate ``(3,)`` (m/s, ``{I}``)."""
        vz = float(ground_velocity[2])
        vah = math.sqrt(max(airspeed * airspeed - vz * vz, 0.0))
        raw = np.array([ground_velocity[0] - vah * math.cos(heading),
                        ground_velocity[1] - vah * math.sin(heading), 0.0])
        if self.wind is None:
            self.wind = raw
        else:
            self.wind = self.wind + (raw - self.wind) * min(1.0, dt / self.tau)
        return self.wind


def air_commands(ground_speed_h: float, climb_rate: float, course_rate: float, course: float,
                 heading: float, measured_ground_speed_h: float, wind: NDArray[np.float64],
                 *, gravity: float) -> tuple[float, float]:
    """``(airspeed, roll)`` commands that fly the ground velocity ``ground_speed_h`` along
    ``course`` (horizontal, m/s), climbing at ``climb_rate``, turning the course at
    ``course_rate`` (rad/s, counter-clockwise positive; the roll is then positive into the
    turn, the sign of the fixed-wing's ``roll_command``).

    Examples
    --------
    Calm air: the fixed-wing's own airspeed and coordinated-turn roll.

    >>> v, phi = air_commands(30.0, 0.0, 0.1, 0.0, 0.0, 30.0, np.zeros(3), gravity=9.80665)
    >>> round(v, 6), round(phi, 6) == round(math.atan(30.0 * 0.1 / 9.80665), 6)
    (30.0, True)
    """
    ax = ground_speed_h * math.cos(course) - float(wind[0])
    ay = ground_speed_h * math.sin(course) - float(wind[1])
    airspeed = math.sqrt(ax * ax + ay * ay + climb_rate * climb_rate)
    c = max(math.cos(course - heading), 0.5)
    roll = math.atan(course_rate * measured_ground_speed_h / (gravity * c))
    return airspeed, roll
