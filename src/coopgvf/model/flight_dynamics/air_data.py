"""The wind an aircraft can estimate from its own sensors, and the wind triangle.

Estimate: the ground velocity (GNSS) minus the air velocity, through a first-order filter::

    w_raw = v_ground - v_air
    w     = w + (w_raw - w) dt / tau                    (tau seconds)

With air data (:func:`air_velocity`, :meth:`WindEstimator.update_air`: true airspeed, angle
of attack and sideslip from an air-data boom, and the attitude), ``v_air`` is the air
velocity vector itself, and the estimate has all three components, the vertical wind
included. With the airspeed and the heading only (:meth:`WindEstimator.update`, what
MAVLink's VFR_HUD gives), ``v_air = sqrt(V^2 - hdot^2) (cos psi, sin psi, 0)``: it neglects
the sideslip, the angle of attack in a bank and the vertical wind (0.5 m/s while turning at
12 degrees of bank in calm air; 1.5 m/s RMS in moderate turbulence, whose lateral gusts
are sideslip until the aircraft weathercocks into them). The simulator's true wind is never
read by the guidance.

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

__all__ = ["WindEstimator", "air_commands", "air_velocity", "command_in_wind"]


def air_velocity(airspeed: float, alpha: float, beta: float, roll: float, pitch: float,
                 heading: float) -> NDArray[np.float64]:
    """The air velocity in ``{I}`` (east, north, up; m/s) from the air data and the attitude.

    ``airspeed`` true, m/s; ``alpha``, ``beta`` angle of attack and sideslip; ``roll``,
    ``pitch`` aerospace signs (right wing down, nose up); ``heading`` the project's (from
    east, counter-clockwise), all in rad. The body-axis air velocity ``V (cos alpha cos beta,
    sin beta, sin alpha cos beta)`` rotated by the Z-Y-X Euler angles into north-east-down.

    Examples
    --------
    Wings level, nose 0.1 rad above a level flight path: the flight path is level.

    >>> [round(float(c), 9) + 0.0 for c in air_velocity(40.0, 0.1, 0.0, 0.0, 0.1, math.pi / 2)]
    [0.0, 40.0, 0.0]
    """
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    u, v, w = airspeed * ca * cb, airspeed * sb, airspeed * sa * cb
    cf, sf, ct, st = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    psi = math.pi / 2 - heading  # from north, clockwise
    cp, sp = math.cos(psi), math.sin(psi)
    north = u * ct * cp + v * (sf * st * cp - cf * sp) + w * (cf * st * cp + sf * sp)
    east = u * ct * sp + v * (sf * st * sp + cf * cp) + w * (cf * st * sp - sf * cp)
    down = -u * st + v * sf * ct + w * cf * ct
    return np.array([east, north, -down])


class WindEstimator:
    """First-order filtered wind estimate in ``{I}`` (east, north, up).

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
        """Take one measurement of the airspeed and heading only; return the filtered
        estimate ``(3,)`` (m/s, ``{I}``; its vertical part 0)."""
        vz = float(ground_velocity[2])
        vah = math.sqrt(max(airspeed * airspeed - vz * vz, 0.0))
        raw = np.array([ground_velocity[0] - vah * math.cos(heading),
                        ground_velocity[1] - vah * math.sin(heading), 0.0])
        return self._filter(raw, dt)

    def update_air(self, ground_velocity: NDArray[np.float64],
                   air_velocity: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """Take one measurement of the air velocity (:func:`air_velocity`); return the
        filtered estimate ``(3,)`` (m/s, ``{I}``, the vertical wind included)."""
        raw = np.asarray(ground_velocity, dtype=float) - np.asarray(air_velocity, dtype=float)
        return self._filter(raw, dt)

    def _filter(self, raw: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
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


def command_in_wind(speed: float, climb_rate: float, turn_rate: float, course: float,
                    heading: float, ground_velocity, wind: NDArray[np.float64], *,
                    v_min: float, v_max: float, bank_max: float,
                    gravity: float) -> tuple[float, float]:
    """``(airspeed, roll)`` commands that fly a guidance command in the estimated wind, within
    the aircraft's limits: what an aircraft's autopilot is given.

    ``speed``, ``climb_rate`` and ``turn_rate`` are a fixed-wing
    :class:`~coopgvf.model.controller.Command`'s (its speed over the ground along the ``course``,
    the climb rate, the course rate); the horizontal ground speed it asks for goes through
    :func:`air_commands` with the measured ``ground_velocity`` (``{I}``, m/s) and
    ``heading``; the airspeed is kept within ``[v_min, v_max]`` and the roll (positive into a
    counter-clockwise turn) within ``bank_max``.

    Examples
    --------
    Calm air, level, turning: the fixed-wing's own airspeed and coordinated-turn roll.

    >>> v, phi = command_in_wind(40.0, 0.0, 0.1, 0.0, 0.0, [40.0, 0.0, 0.0], np.zeros(3),
    ...                          v_min=30.0, v_max=55.0, bank_max=0.52, gravity=9.80665)
    >>> v, round(phi, 6) == round(math.atan(40.0 * 0.1 / 9.80665), 6)
    (40.0, True)
    """
    vg_h = math.sqrt(max(speed ** 2 - climb_rate ** 2, 0.0))
    air, roll = air_commands(vg_h, climb_rate, turn_rate, course, heading,
                             math.hypot(ground_velocity[0], ground_velocity[1]), wind,
                             gravity=gravity)
    return min(max(air, v_min), v_max), min(max(roll, -bank_max), bank_max)
