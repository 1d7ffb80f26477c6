"""The inner loops that fly a JSBSim aircraft to the guidance's roll, climb-rate and airspeed.

Four PI(D) loops, run at JSBSim's rate (signs: positive aileron rolls right, positive
elevator pitches nose down, positive rudder yaws nose left)::

    aileron  = sat( K_phi (phi_c - phi) + I_phi - K_p p )                    roll
    theta_c  = theta_trim + asin((hdot_c - w_up) / V) + K_h (hdot_c - hdot) + I_h
               + K_vtheta (V - V_c)                                         climb rate
    elevator = sat( -K_theta (theta_c - theta) + K_q q )                      pitch
    throttle = sat( throttle_trim + K_ff (hdot_c - w_up) + K_v (V_c - V) + I_v, 0, 1 )
                                                                             airspeed
    rudder   = sat( -K_beta beta - I_beta )                                   turn coordination

Speed priority: while the throttle sits at a stop (full with the airspeed below ``V_c``, or
idle above it) the engine cannot give the energy the climb and the airspeed ask for, and the
climb-rate command gives way, ``hdot_c <- hdot_c - K_prio (V_c - V)``, before its prefilter:
the aircraft keeps its airspeed (and its place along the path) and gives up height, as a
total-energy controller does.

``w_up`` is the vertical wind the aircraft estimates (0 without air data): the
feed-forwards of the flight path and of the throttle are those of the climb through the air,
``hdot_c - w_up``, so that a downdraft is met at once by the pitch and the power a climb
through the air needs, not after it has become a climb-rate error.

``I_*`` are integrals of the same errors times ``Ki_*``, frozen while their output saturates
(anti-windup); the roll and sideslip integrals start at the trim's aileron and rudder.
``hdot_c`` goes through a first-order prefilter (``climb_tau``) first. ``phi`` here is
JSBSim's (positive right wing down); the loop converts the guidance's coordinated-turn roll
(positive into a counter-clockwise turn) into it. The gains
(:class:`AutopilotGains`, tuned on the c172x at 35-50 m/s) give the step responses stated in
docs/real-dynamics.md and checked by ``tests/test_aircraft.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopgvf.model.flight_dynamics.airframe import JSBSimAircraft

__all__ = ["Autopilot", "AutopilotGains"]


@dataclass(frozen=True)
class AutopilotGains:
    """Gains of the inner loops; commands are JSBSim's normalised ones (-1..1, throttle 0..1).

    ==================  =====================================  ======================
    gain                meaning                                unit
    ==================  =====================================  ======================
    ``roll_kp``         ``K_phi``: aileron per roll error      1/rad
    ``roll_ki``         integral of the roll error             1/(rad s)
    ``roll_kd``         ``K_p``: roll-rate damping             s/rad
    ``climb_tau``       first-order prefilter of ``hdot_c``    s
    ``climb_kp``        ``K_h``: pitch per climb-rate error    rad s/m
    ``climb_ki``        integral of the climb-rate error       rad/m
    ``pitch_kp``        ``K_theta``: elevator per pitch error  1/rad
    ``pitch_kd``        ``K_q``: pitch-rate damping            s/rad
    ``pitch_max``       pitch command within trim +- this      rad
    ``pitch_speed``     ``K_vtheta``: pitch per airspeed       rad s/m
                        excess (damps the phugoid)
    ``speed_kp``        ``K_v``: throttle per airspeed error   s/m
    ``speed_ki``        integral of the airspeed error         1/m
    ``climb_throttle``  ``K_ff``: throttle per m/s of climb    s/m
    ``beta_kp``         ``K_beta``: rudder per sideslip        1/rad
    ``beta_ki``         integral of the sideslip               1/(rad s)
    ``speed_priority``  ``K_prio``: climb rate given up per    1
                        m/s of airspeed error while the
                        throttle is at a stop
    ==================  =====================================  ======================

    Examples
    --------
    >>> AutopilotGains().roll_kp
    8.0
    """

    roll_kp: float = 8.0
    roll_ki: float = 0.2
    roll_kd: float = 1.0
    climb_tau: float = 2.0
    climb_kp: float = 0.08
    climb_ki: float = 0.005
    pitch_kp: float = 3.0
    pitch_kd: float = 1.5
    pitch_max: float = 0.35
    pitch_speed: float = 0.02
    speed_kp: float = 0.3
    speed_ki: float = 0.05
    climb_throttle: float = 0.1
    beta_kp: float = 5.0
    beta_ki: float = 0.5
    speed_priority: float = 1.0


class Autopilot:
    """The inner loops of one aircraft (state: the four integrals).

    Parameters
    ----------
    aircraft : JSBSimAircraft
        Gives the trim (throttle, pitch) and JSBSim's step ``dt``.
    gains : AutopilotGains
    """

    def __init__(self, aircraft: JSBSimAircraft, gains: AutopilotGains | None = None):
        self.gains = AutopilotGains() if gains is None else gains
        self.dt = aircraft.dt
        self.throttle_trim = aircraft.trim_throttle
        self.pitch_trim = aircraft.trim_pitch
        # the integrals start at the trim's aileron and rudder (propeller torque and slipstream)
        self.i_roll, self.i_beta = aircraft.trim_aileron, -aircraft.trim_rudder
        self.i_climb = self.i_speed = 0.0
        self.climb_f = 0.0  # the climb-rate command through its first-order prefilter
        self.throttle_stop = 0  # +1: the last throttle was full, -1: idle, 0: neither
        self._climb_a = min(1.0, self.dt / self.gains.climb_tau)

    def update(self, state: tuple[float, ...], roll: float, climb_rate: float,
               airspeed: float, updraft: float = 0.0) -> tuple[float, float, float, float]:
        """``(aileron, elevator, rudder, throttle)`` for the commanded roll (rad, JSBSim's
        sign: right wing down), climb rate (m/s) and true airspeed (m/s), from the aircraft's
        :meth:`~coopgvf.model.flight_dynamics.airframe.JSBSimAircraft.attitude` ``state``;
        ``updraft`` is the
        estimated vertical wind ``w_up`` (m/s, up positive)."""
        # the same loops as the docstring's, written for speed (it runs at every JSBSim step
        # of every aircraft): locals, and the saturations inline
        g, dt = self.gains, self.dt
        phi, pitch, v_air, p, q, beta, hdot = state
        # roll by aileron, with rate damping
        e_roll = roll - phi
        aileron = g.roll_kp * e_roll + self.i_roll - g.roll_kd * p
        if -1.0 < aileron < 1.0:
            self.i_roll += g.roll_ki * e_roll * dt
        elif aileron <= -1.0:
            aileron = -1.0
        else:
            aileron = 1.0
        # climb rate by pitch (flight-path feed-forward), pitch by elevator
        v = v_air if v_air > 1.0 else 1.0
        stop = self.throttle_stop
        if stop and (airspeed - v_air) * stop > 0.0:  # speed priority (see the module)
            climb_rate -= g.speed_priority * (airspeed - v_air)
        climb_rate = self.climb_f = self.climb_f + (climb_rate - self.climb_f) * self._climb_a
        e_climb = climb_rate - hdot
        climb_air = climb_rate - updraft  # the climb through the air
        sin_gamma = climb_air / v
        sin_gamma = -0.9 if sin_gamma < -0.9 else 0.9 if sin_gamma > 0.9 else sin_gamma
        trim = self.pitch_trim
        theta_c = trim + math.asin(sin_gamma) + g.climb_kp * e_climb + self.i_climb \
            + g.pitch_speed * (v_air - airspeed)
        if theta_c < trim - g.pitch_max:
            theta_c = trim - g.pitch_max
        elif theta_c > trim + g.pitch_max:
            theta_c = trim + g.pitch_max
        else:
            self.i_climb += g.climb_ki * e_climb * dt
        elevator = -g.pitch_kp * (theta_c - pitch) + g.pitch_kd * q
        elevator = -1.0 if elevator < -1.0 else 1.0 if elevator > 1.0 else elevator
        # airspeed by throttle
        e_v = airspeed - v_air
        throttle = self.throttle_trim + g.climb_throttle * climb_air + g.speed_kp * e_v \
            + self.i_speed
        if 0.0 < throttle < 1.0:
            self.i_speed += g.speed_ki * e_v * dt
            self.throttle_stop = 0
        elif throttle <= 0.0:
            throttle, self.throttle_stop = 0.0, -1
        else:
            throttle, self.throttle_stop = 1.0, 1
        # turn coordination: rudder from sideslip
        rudder = -g.beta_kp * beta - self.i_beta
        if -1.0 < rudder < 1.0:
            self.i_beta += g.beta_ki * beta * dt
        elif rudder <= -1.0:
            rudder = -1.0
        else:
            rudder = 1.0
        return aileron, elevator, rudder, throttle
