"""ArduPlane's inner loops while GUIDED holds a forced attitude, as ``coopgvf sitl`` models
them: the pitch of ``SET_ATTITUDE_TARGET`` held as a pitch *attitude* by the elevator, the
throttle forced (the target's thrust, when its type-mask bit is clear and ``TRIM_THROTTLE`` >
1) or set by a total-energy loop from the height and airspeed demands (:class:`EnergyThrottle`,
in the place of ArduPlane's TECS, ``AP_TECS::update_pitch_throttle``).

The rules follow ``ArduPlane/mode_guided.cpp`` (``ModeGuided::update``: the forced roll and
pitch within ``g2.guided_timeout``, clamped to the roll and pitch limits; the forced throttle
gated on ``aparm.throttle_cruise > 1``; else ``calc_throttle``, TECS) and
``ArduPlane/Attitude.cpp`` (``stabilize_pitch``: the demanded pitch is ``nav_pitch_cd`` plus
``PTCH_TRIM_DEG``, 0 by default).
"""

from __future__ import annotations

from coopgvf.model.flight_dynamics.autopilot import Autopilot

_G = 9.80665


class EnergyThrottle:
    """A TECS-like throttle: the specific total energy ``g h + v^2 / 2`` driven to its demand.

    ``STEdot_dem = (g e_h + v e_v) / tau`` (clamped to the climb the engine can give),
    ``throttle = trim + k (STEdot_dem - STEdot) + k_ff STEdot_dem + I``, the integral of the
    energy error frozen at the stops. Time constant ``tau`` 5 s (``TECS_TIME_CONST``).
    """

    def __init__(self, trim_throttle: float, dt: float, tau: float = 5.0):
        self.trim, self.dt, self.tau = trim_throttle, dt, tau
        self.k, self.k_ff, self.ki = 0.01, 0.008, 0.0004
        self.integral = 0.0
        self.v_prev: float | None = None
        self.vdot = 0.0

    def update(self, h: float, hdot: float, v: float, h_dem: float, v_dem: float) -> float:
        """Throttle in [0, 1] for the height ``h`` (m), its rate, the airspeed ``v`` (m/s) and
        the demands."""
        if self.v_prev is not None:
            a = min(1.0, self.dt / 0.5)
            self.vdot += ((v - self.v_prev) / self.dt - self.vdot) * a
        self.v_prev = v
        err = _G * (h_dem - h) + v * (v_dem - v)
        dem = max(-25.0, min(25.0, err / self.tau))
        rate = _G * hdot + v * self.vdot
        thr = self.trim + self.k * (dem - rate) + self.k_ff * dem + self.integral
        if 0.0 < thr < 1.0:
            self.integral += self.ki * err * self.dt / self.tau
        return min(max(thr, 0.0), 1.0)


class AttitudeHold:
    """``(aileron, elevator, rudder)`` holding a roll (JSBSim's sign) and a pitch attitude
    (rad, nose up): the roll and sideslip loops of ``ap`` (the same aircraft's
    :class:`~coopgvf.model.flight_dynamics.autopilot.Autopilot`), and its pitch loop
    (``K_theta``, ``K_q``) on the pitch itself with an integral (as ArduPlane's pitch
    controller has, ``PTCH_RATE_I``), so that the pitch is held without a steady error."""

    def __init__(self, ap: Autopilot, ki: float = 2.0):
        self.ap, self.ki = ap, ki
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, state, roll: float, pitch: float, v_dem: float
               ) -> tuple[float, float, float]:
        ap = self.ap
        aileron, _, rudder, _ = ap.update(state, roll, 0.0, v_dem)
        ap.i_climb = ap.i_speed = ap.climb_f = 0.0  # ap's climb loop is not flying
        g = ap.gains
        e = pitch - state[1]
        elevator = -g.pitch_kp * e + g.pitch_kd * state[4] - self.integral
        if -1.0 < elevator < 1.0:
            self.integral += self.ki * e * ap.dt
        return aileron, min(max(elevator, -1.0), 1.0), rudder
