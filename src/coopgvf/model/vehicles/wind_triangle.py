"""The wind triangle of a kinematic fixed-wing in a steady wind (vectorised over agents).

The guidance asks for a ground velocity ``V_h e + (0, 0, hdot + w_z)`` (``e`` along the
course ``psi``, ``hdot`` the climb through the air); in the steady wind ``w`` the aircraft
flies the airspeed and the heading ``psi_a`` that keep the course::

    V_need = sqrt(|V_h e - w_h|^2 + hdot^2)           the airspeed that gives it
    V_a    = sat(V_need, v_min, v_max)                the airspeed flown
    V_ah   = sqrt(V_a^2 - hdot^2)                     its horizontal part
    G      = w_h.e + sqrt(V_ah^2 - (w_h x e)^2)       the ground speed along e (V_h unless
                                                      V_a saturates)
    psi_a  = atan2(G e_y - w_y, G e_x - w_x)          the air heading
    phi    = atan(omega G / (g0 cos(psi - psi_a)))    the roll of the coordinated turn

the last for the course rate ``omega``, with ``cos(psi - psi_a)`` kept at least 0.5 (a crab
angle of 60 degrees) so that a crosswind close to the airspeed cannot divide by zero.
:meth:`coopgvf.engine.vehicle_system.VehicleSystem.apply_wind` flies the commands so, and
:meth:`coopgvf.engine.vehicle_system.VehicleSystem.demand` writes the converged motion's needs with
the same function: the two agree by construction. (``cg_wind`` in ``_core.h`` is the same
for one agent, for the compiled RK4.)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MIN_CRAB_COSINE", "WindTriangle", "wind_triangle"]

#: The least ``cos(psi - psi_a)`` the roll of the coordinated turn in wind divides by.
MIN_CRAB_COSINE = 0.5


class WindTriangle(NamedTuple):
    """What :func:`wind_triangle` gives, each of shape ``(N,)`` (``e`` ``(N, 2)``)."""

    #: The airspeed the ground velocity needs, m/s (not saturated).
    airspeed_needed: NDArray[np.float64]
    #: The airspeed flown, ``sat(airspeed_needed, v_min, v_max)``, m/s.
    airspeed: NDArray[np.float64]
    #: The horizontal ground speed along the course at that airspeed, m/s.
    ground_speed: NDArray[np.float64]
    #: The air heading that keeps the course, rad.
    air_heading: NDArray[np.float64]
    #: The roll of the coordinated turn at the course rate (not limited), rad.
    roll: NDArray[np.float64]
    #: The course's unit vector ``(cos psi, sin psi)``.
    e: NDArray[np.float64]


def wind_triangle(ground_speed_h: ArrayLike, course: ArrayLike, climb: ArrayLike,
                  course_rate: ArrayLike, wind: ArrayLike, v_lo: ArrayLike, v_hi: ArrayLike,
                  g0: ArrayLike) -> WindTriangle:
    """Airspeed, ground speed, air heading and roll that fly a ground velocity in wind.

    Parameters
    ----------
    ground_speed_h : array_like, shape (N,)
        The horizontal ground speed wanted along the course, m/s.
    course : array_like, shape (N,)
        The course ``psi``, rad.
    climb : array_like, shape (N,)
        The climb rate through the air ``hdot``, m/s (the ground's vertical velocity is
        ``hdot + w_z``).
    course_rate : array_like, shape (N,)
        The course's turn rate ``omega``, rad/s.
    wind : array_like, shape (3,)
        The air's velocity in ``{I}``, m/s.
    v_lo, v_hi : array_like, shape (N,)
        The airspeed range.
    g0 : array_like, shape (N,)
        Gravity, m/s^2.

    Returns
    -------
    WindTriangle

    Examples
    --------
    30 m/s east with a 10 m/s wind from the south: the aircraft crabs into it at
    ``sqrt(30^2 + 10^2)`` m/s of airspeed and keeps its 30 m/s over the ground.

    >>> tri = wind_triangle([30.0], [0.0], [0.0], [0.0], [0.0, 10.0, 0.0], [12.0], [40.0],
    ...                     [9.80665])
    >>> tri.airspeed_needed.round(4).tolist(), tri.ground_speed.round(12).tolist()
    ([31.6228], [30.0])
    >>> bool(np.isclose(tri.air_heading[0], np.arctan2(-10.0, 30.0)))
    True
    """
    vh = np.asarray(ground_speed_h, dtype=float)
    psi = np.asarray(course, dtype=float)
    climb = np.asarray(climb, dtype=float)
    w = np.asarray(wind, dtype=float)
    e = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    air = vh[:, None] * e - w[:2]
    need = np.sqrt(np.sum(air * air, axis=-1) + climb**2)
    va = np.clip(need, v_lo, v_hi)
    vah = np.sqrt(np.maximum(va * va - climb * climb, 0.0))
    along = e @ w[:2]
    cross = e[:, 0] * w[1] - e[:, 1] * w[0]
    g = along + np.sqrt(np.maximum(vah * vah - cross * cross, 0.0))
    psi_a = np.arctan2(g * e[:, 1] - w[1], g * e[:, 0] - w[0])
    with np.errstate(invalid="ignore"):
        roll = np.arctan(np.asarray(course_rate, dtype=float) * g / (
            g0 * np.maximum(np.cos(psi - psi_a), MIN_CRAB_COSINE)))
    return WindTriangle(need, va, g, psi_a, roll, e)
