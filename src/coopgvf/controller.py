"""The guidance law of one agent, for use on board at a fixed rate (outside the simulator).

A :class:`Controller` holds one agent's vehicle model, the field, the target's model and the
agent's links; :meth:`Controller.command` turns what the agent knows at a control tick — the
time, its own state, the target's state and its neighbours' ``theta`` — into the command of
its vehicle, and advances its own ``theta`` by one fixed step::

    ctrl = Controller.from_scenario("paper-2d-unicycle", agent=1, rate=50.0)
    cmd = ctrl.command(t, [x, y, psi], zeta, {2: theta_2})
    cmd.speed, cmd.turn_rate      # unicycle: speed and heading rate
    cmd.roll, cmd.climb_rate      # fixed-wing: bank and climb rate (and cmd.speed: airspeed)
    cmd.velocity                  # integrator: the inertial velocity
    cmd.theta                     # the updated theta, to broadcast

It computes exactly what :class:`coopgvf.vehicles.VehicleSystem` integrates (the tests compare
the two at the same states). For the common case — a closed-form path
(:class:`~coopgvf.paths.TrigPath`) on a rigid frame, a target whose kinematics are
:class:`~coopgvf.kinematics.Static`, :class:`~coopgvf.kinematics.Unicycle`,
:class:`~coopgvf.kinematics.Aircraft` or :class:`~coopgvf.kinematics.Prescribed` — one
command is one compiled call (numba) plus the target's inputs at ``t +- h``: a few
microseconds to a few tens; any other problem goes through the vectorised numpy code of the
simulator (about a millisecond).

``target_state`` is the target's state ``zeta`` (its rate then comes from the target's
model), or ``(zeta, zetadot)``, or ``(zeta, zetadot, zetaddot)`` when the second derivative is
measured too (then the target's model is not used at all).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.field import GuidingField
from coopgvf.kinematics import (
    AbstractKinematics,
    Aircraft,
    Prescribed,
    Static,
    TimeFunction,
    Unicycle,
)
from coopgvf.paths.trig import TrigPath
from coopgvf.rotations import PITCH_MARGIN, euler_rates_zyx
from coopgvf.simulation import CooperativeSystem
from coopgvf.transforms import AbstractTransform, Rigid2D, Rigid3D
from coopgvf.vehicles import (
    SPEED_EPS,
    TIME_STEP,
    IntegratorModel,
    VehicleModel,
    VehicleParams,
    VehicleSystem,
    field_jacobians,
    field_time_derivative,
    vehicle_laws,
)

__all__ = ["Command", "Controller", "target_rate"]


class Command(NamedTuple):
    """One agent's command at one tick.

    ``velocity`` is the inertial velocity the command produces (the command itself for an
    integrator); ``speed`` the commanded speed (airspeed of a fixed-wing); ``turn_rate`` the
    heading-rate command ``omega`` (NaN for an integrator); ``roll`` and ``climb_rate`` the
    fixed-wing's bank and climb commands (NaN otherwise); ``heading`` the field's direction
    ``psi_d``; ``thetadot`` and ``theta`` (after the step) the virtual coordinate.
    """

    velocity: NDArray[np.float64]
    speed: float
    turn_rate: float
    roll: float
    climb_rate: float
    heading: float
    thetadot: float
    theta: float


# ----------------------------------------------------------------------------- fast inputs


def _scalar(fn: TimeFunction) -> Callable[[float], float]:
    """A fast scalar evaluator of a function of time (number, formula or callable)."""
    if fn.is_constant:
        value = fn(0.0)
        return lambda t: value
    if fn.formula is not None:
        compiled = fn.formula._compiled()
        return lambda t: float(compiled(t))
    return lambda t: float(fn(t))


@nb.njit(cache=True)
def _aircraft_rate(att, uvw, pqr, out):  # pragma: no cover - compiled
    cr, sr = np.cos(att[0]), np.sin(att[0])
    cp, sp = np.cos(att[1]), np.sin(att[1])
    cy, sy = np.cos(att[2]), np.sin(att[2])
    u, v, w = uvw[0], uvw[1], uvw[2]
    out[0] = cy * cp * u + (cy * sp * sr - sy * cr) * v + (cy * sp * cr + sy * sr) * w
    out[1] = sy * cp * u + (sy * sp * sr + cy * cr) * v + (sy * sp * cr - cy * sr) * w
    out[2] = -sp * u + cp * sr * v + cp * cr * w
    a = pqr[1] * sr + pqr[2] * cr
    out[3] = pqr[0] + a * np.tan(att[1])
    out[4] = pqr[1] * cr - pqr[2] * sr
    out[5] = a / cp


def target_rate(kinematics: AbstractKinematics) -> Callable[[float, ArrayLike], NDArray]:
    """``zetadot = rate(t, zeta)``: the target's kinematics, fast for the built-in targets.

    Equal to ``kinematics.derivative`` (to round-off); falls back to it for other targets.

    Examples
    --------
    >>> tgt = Unicycle([0.0, 0.0], 0.0, speed=1.0, turn_rate="0.5*sin(t)")
    >>> rate = target_rate(tgt)
    >>> bool(np.allclose(rate(1.0, [0.0, 0.0, 0.3]), tgt.derivative(1.0, [0.0, 0.0, 0.3])))
    True
    """
    if isinstance(kinematics, Static):
        zeros = np.zeros(kinematics.state_size)
        return lambda t, zeta: zeros.copy()
    if isinstance(kinematics, Unicycle):
        v, w = _scalar(kinematics.speed), _scalar(kinematics.turn_rate)

        def unicycle(t, zeta):
            speed, psi = v(t), zeta[2]
            return np.array([speed * math.cos(psi), speed * math.sin(psi), w(t)])

        return unicycle
    if isinstance(kinematics, Aircraft):
        uvw_f = [_scalar(f) for f in kinematics.body_velocity]
        pqr_f = [_scalar(f) for f in kinematics.body_rates]
        limit = np.pi / 2 - PITCH_MARGIN

        def aircraft(t, zeta):
            att = np.asarray(zeta, dtype=float)[3:6]
            pitch = math.atan2(math.sin(att[1]), math.cos(att[1]))
            uvw = np.array([f(t) for f in uvw_f])
            pqr = np.array([f(t) for f in pqr_f])
            if abs(pitch) > limit:
                euler_rates_zyx(att, pqr)  # raises AttitudeSingularityError
            out = np.empty(6)
            _aircraft_rate(att, uvw, pqr, out)
            return out

        return aircraft
    if isinstance(kinematics, Prescribed):
        rates = [f._compiled() for f in kinematics._rates]
        return lambda t, zeta: np.array([float(f(t)) for f in rates])
    return kinematics.derivative


# ----------------------------------------------------------------------------- compiled law

_EPS = SPEED_EPS


@nb.njit(cache=True)
def _law(n, u, chi_theta, coupling, dudx, dudth, dudt, psi, vp, out):  # pragma: no cover
    """The single-agent form of :func:`coopgvf.vehicles.vehicle_laws` (same operations)."""
    eps = _EPS
    code = vp[0]
    v_lo, v_hi, v_const, w_max, k_psi, bank, climb, g0 = (
        vp[1], vp[2], vp[3], vp[4], vp[5], vp[6], vp[7], vp[8])
    norm = 0.0
    for a in range(n):
        norm += u[a] * u[a]
    norm = np.sqrt(norm)
    safe = max(norm, eps)
    xdot = np.empty(n)
    const = not np.isnan(v_const)
    steered = code != 0.0
    fw = code == 2.0
    nan = np.nan
    roll = nan
    climb_c = nan
    omega = nan
    psi_d = np.arctan2(u[1], u[0])
    psid_dot = nan
    if not steered:
        scale = min(1.0, v_hi / safe)
        speed = 0.0
        for a in range(n):
            xdot[a] = u[a] * scale
            speed += xdot[a] * xdot[a]
        speed = np.sqrt(speed)
        thetadot = chi_theta + coupling
    else:
        v = v_const if const else min(max(norm, v_lo), v_hi)
        thetadot = (chi_theta * v_const / safe if const else chi_theta) + coupling
        vh = v
        if n == 3:
            cmax = min(climb, v)
            climb_c = min(max(u[2], -cmax), cmax)
            vh = np.sqrt(max(v * v - climb_c * climb_c, 0.0))
            xdot[2] = climb_c
        xdot[0] = vh * np.cos(psi)
        xdot[1] = vh * np.sin(psi)
        udot0 = dudx[0, 0] * xdot[0] + dudx[0, 1] * xdot[1]
        udot1 = dudx[1, 0] * xdot[0] + dudx[1, 1] * xdot[1]
        if n == 3:
            udot0 += dudx[0, 2] * xdot[2]
            udot1 += dudx[1, 2] * xdot[2]
        udot0 += dudth[0] * thetadot + dudt[0]
        udot1 += dudth[1] * thetadot + dudt[1]
        uh2 = u[0] * u[0] + u[1] * u[1]
        psid_dot = (u[0] * udot1 - u[1] * udot0) / (uh2 + eps * eps)
        w_lim = w_max
        if fw:
            w_lim = min(w_lim, g0 * np.tan(bank) / v)
        e = psi_d - psi
        se, ce = np.sin(e), np.cos(e)
        corr = se if ce >= 0 else (1.0 if se >= 0 else -1.0)
        omega = min(max(psid_dot + k_psi * corr, -w_lim), w_lim)
        if fw:
            roll = np.arctan(v * omega / g0)
        speed = v
    for a in range(n):
        out[a] = xdot[a]
    out[n] = speed
    out[n + 1] = omega
    out[n + 2] = roll
    out[n + 3] = climb_c
    out[n + 4] = psi_d
    out[n + 5] = thetadot
    out[n + 6] = psid_dot
    out[n + 7] = norm


@nb.njit(cache=True)
def _path(theta, amp, frq, pha, off, slo, f, d1, d2):  # pragma: no cover - compiled
    n = amp.shape[0]
    for a in range(n):
        f[a] = off[a] + slo[a] * theta
        d1[a] = slo[a]
        d2[a] = 0.0
        for m in range(amp.shape[1]):
            arg = frq[a, m] * theta + pha[a, m]
            c, s = np.cos(arg), np.sin(arg)
            f[a] += amp[a, m] * c
            d1[a] -= amp[a, m] * frq[a, m] * s
            d2[a] -= amp[a, m] * frq[a, m] * frq[a, m] * c


@nb.njit(cache=True)
def _frame(n, zeta, zetadot, c, xd, vd, w):  # pragma: no cover - compiled
    """Rotation ``C`` ({P} -> {I}), position, velocity and body rates of a rigid frame."""
    if n == 2:
        cs, sn = np.cos(zeta[2]), np.sin(zeta[2])
        c[0, 0], c[0, 1], c[1, 0], c[1, 1] = cs, -sn, sn, cs
        xd[0], xd[1] = zeta[0], zeta[1]
        vd[0], vd[1] = zetadot[0], zetadot[1]
        w[0], w[1], w[2] = 0.0, 0.0, zetadot[2]
        return
    cr, sr = np.cos(zeta[3]), np.sin(zeta[3])
    cp, sp = np.cos(zeta[4]), np.sin(zeta[4])
    cy, sy = np.cos(zeta[5]), np.sin(zeta[5])
    c[0, 0], c[0, 1], c[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    c[1, 0], c[1, 1], c[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    c[2, 0], c[2, 1], c[2, 2] = -sp, cp * sr, cp * cr
    for a in range(3):
        xd[a] = zeta[a]
        vd[a] = zetadot[a]
    dr, dp, dy = zetadot[3], zetadot[4], zetadot[5]
    w[0] = dr - dy * sp
    w[1] = dp * cr + dy * sr * cp
    w[2] = -dp * sr + dy * cr * cp


@nb.njit(cache=True)
def _command(x, psi, theta, zs, zds, h, amp, frq, pha, off, slo, fp, vp, coupling,
             out):  # pragma: no cover - compiled
    """Field, exact Jacobians, time derivative and vehicle law of one agent on a rigid frame.

    ``zs, zds (3, m)``: the target's state and rate at ``t``, ``t + h``, ``t - h``;
    ``fp = (k_1..k_n, g_x1..g_xn, g, s)``; ``vp`` the vehicle's parameter row.
    """
    n = x.shape[0]
    f = np.empty(n)
    d1 = np.empty(n)
    d2 = np.empty(n)
    _path(theta, amp, frq, pha, off, slo, f, d1, d2)
    g, sg = fp[2 * n], fp[2 * n + 1]
    c = np.zeros((n, n))
    xd = np.empty(n)
    vd = np.empty(n)
    w = np.empty(3)
    xp = np.empty(n)
    rhs = np.empty(n)
    us = np.empty((3, n))
    chi_theta = 0.0
    dudx = np.zeros((n, n))
    dudth = np.zeros(n)
    for j in range(3):
        _frame(n, zs[j], zds[j], c, xd, vd, w)
        for a in range(n):  # P X = C^T (X - X_d)
            acc = 0.0
            for b in range(n):
                acc += c[b, a] * (x[b] - xd[b])
            xp[a] = acc
        ct = sg
        for a in range(n):
            kp = fp[a] * (xp[a] - f[a])
            rhs[a] = sg * d1[a] - fp[n + a] * kp
            ct += g * kp * d1[a]
        if j == 0:
            chi_theta = ct
        if n == 2:
            rhs[0] += -w[2] * xp[1]
            rhs[1] += w[2] * xp[0]
        else:
            r0 = w[1] * xp[2] - w[2] * xp[1]
            r1 = w[2] * xp[0] - w[0] * xp[2]
            r2 = w[0] * xp[1] - w[1] * xp[0]
            rhs[0] += r0
            rhs[1] += r1
            rhs[2] += r2
        for a in range(n):
            acc = vd[a]
            for b in range(n):
                acc += c[a, b] * rhs[b]
            us[j, a] = acc
        if j == 0:
            # exact Jacobians at t: du/dX = C (A + [w]x) C^T, du/dtheta = C dchi_x/dtheta
            inner = np.zeros((n, n))
            for a in range(n):
                inner[a, a] = -fp[n + a] * fp[a]
            if n == 2:
                inner[0, 1] -= w[2]
                inner[1, 0] += w[2]
            else:
                inner[0, 1] -= w[2]
                inner[0, 2] += w[1]
                inner[1, 0] += w[2]
                inner[1, 2] -= w[0]
                inner[2, 0] -= w[1]
                inner[2, 1] += w[0]
            for a in range(n):
                for b in range(n):
                    acc = 0.0
                    for p in range(n):
                        for q in range(n):
                            acc += c[a, p] * inner[p, q] * c[b, q]
                    dudx[a, b] = acc
            for a in range(n):
                acc = 0.0
                for b in range(n):
                    acc += c[a, b] * (sg * d2[b] + fp[n + b] * fp[b] * d1[b])
                dudth[a] = acc
    u = us[0].copy()
    dudt = np.empty(n)
    for a in range(n):
        dudt[a] = (us[1, a] - us[2, a]) / (2.0 * h)
    _law(n, u, chi_theta, coupling, dudx, dudth, dudt, psi, vp, out)
    for a in range(n):
        out[n + 8 + a] = u[a]
    out[2 * n + 8] = chi_theta


# ----------------------------------------------------------------------------- the API


class Controller:
    """The guidance law of one agent, evaluated at a fixed rate on board.

    Parameters
    ----------
    field : GuidingField
        The field in the target's frame.
    kinematics : AbstractKinematics
        The target's model (its rate when not measured, and the frame).
    vehicle : VehicleModel, optional
        The agent's model (a plain integrator by default).
    transform : AbstractTransform, optional
        ``{I} -> {P}`` (the target's rigid frame by default).
    neighbours : sequence of (int, float, float)
        ``(j, Delta_ij, a_ij)`` per neighbour ``j`` (agent numbers from 1): the consensus term
        is ``c_i = -sum_j a_ij (theta_i - theta_j - Delta_ij)``.
    k_c : float
        Coordination gain.
    rate : float
        Control rate, Hz: :meth:`command` advances ``theta`` by ``thetadot / rate``.
    theta : float
        Initial virtual coordinate.
    agent : int
        This agent's number (from 1), for messages.

    Examples
    --------
    >>> ctrl = Controller.from_scenario("paper-2d-unicycle", agent=1, rate=50.0)
    >>> cmd = ctrl.command(0.0, [2.0, 1.0, 1.88], [0.0, 0.0, np.pi / 4], {2: 0.0})
    >>> round(cmd.speed, 3), round(cmd.turn_rate, 3), round(cmd.theta, 4)
    (1.92, 0.887, 0.0216)
    """

    def __init__(
        self,
        field: GuidingField,
        kinematics: AbstractKinematics,
        vehicle: VehicleModel | None = None,
        *,
        transform: AbstractTransform | None = None,
        neighbours: Sequence[tuple[int, float, float]] = (),
        k_c: float = 0.0,
        rate: float = 50.0,
        theta: float = 0.0,
        agent: int = 1,
    ):
        self.field = field
        self.kinematics = kinematics
        self.vehicle = IntegratorModel() if vehicle is None else vehicle
        if not isinstance(self.vehicle, VehicleModel):
            raise CoopGVFError(f"vehicle must be a VehicleModel, got {type(vehicle).__name__}")
        self.transform = kinematics.transform() if transform is None else transform
        self.dim = field.dim
        self.vehicle.check_dim(self.dim)
        if self.transform.dim != self.dim or kinematics.dim != self.dim:
            raise CoopGVFError("the field, the target and the transform must have one dimension")
        rate = float(rate)
        if not math.isfinite(rate) or rate <= 0:
            raise CoopGVFError(f"rate must be a number of Hz > 0, got {rate!r}")
        self.rate, self.dt = rate, 1.0 / rate
        self.k_c = float(k_c)
        self.agent = int(agent)
        self.neighbours = tuple(int(j) for j, _, _ in neighbours)
        self._delta = np.array([float(d) for _, d, _ in neighbours])
        self._weight = np.array([float(w) for _, _, w in neighbours])
        self.theta = float(theta)
        self.theta0 = self.theta
        self.params = VehicleParams([self.vehicle])
        self._vp = np.array([float(self.vehicle.code), *self.vehicle.row()])
        self._rate = target_rate(kinematics)
        self._own = self.dim + (1 if self.vehicle.has_heading else 0)
        path = field.path
        self.compiled = isinstance(path, TrigPath) and type(self.transform) in (Rigid2D, Rigid3D)
        if self.compiled:
            self._arrays = (np.ascontiguousarray(path._amp), np.ascontiguousarray(path._freq),
                            np.ascontiguousarray(path._phase),
                            np.ascontiguousarray(path._offset, dtype=float),
                            np.ascontiguousarray(path._slope, dtype=float))
            self._fp = np.concatenate([field.k, field.g_x, [field.g, field.sign]])
            self._out = np.empty(2 * self.dim + 9)

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_system(cls, system: CooperativeSystem, agent: int, *, rate: float = 50.0):
        """The controller of agent ``agent`` (from 1) of a (vehicle) system."""
        n_agents = system.n_agents
        if not 1 <= int(agent) <= n_agents:
            raise CoopGVFError(f"agent must be 1..{n_agents}, got {agent!r}")
        i = int(agent)
        vehicle = system.vehicles[i - 1] if isinstance(system, VehicleSystem) else None
        neighbours = []
        form = system.formation
        if form is not None and system.k_c:
            for (a, b), d, w in zip(form.edges, form.offsets, form.weights, strict=True):
                if a == i:
                    neighbours.append((b, float(d), float(w)))
                elif b == i:
                    neighbours.append((a, -float(d), float(w)))
        return cls(system.field, system.kinematics, vehicle, transform=system.transform,
                   neighbours=neighbours, k_c=system.k_c, rate=rate,
                   theta=float(system.thetas[i - 1]), agent=i)

    @classmethod
    def from_scenario(cls, scenario, agent: int, *, rate: float = 50.0,
                      overrides: Sequence[str] = ()):
        """The controller of agent ``agent`` of a scenario (a Scenario, file or built-in)."""
        from coopgvf.scenario import Scenario, load_scenario

        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, overrides)
        return cls.from_system(scenario.build_system(), agent, rate=rate)

    def reset(self, theta: float | None = None) -> None:
        """Set ``theta`` back to its initial value (or to ``theta``)."""
        self.theta = self.theta0 if theta is None else float(theta)

    # -- evaluation -----------------------------------------------------------------------
    def coupling(self, theta: float, neighbour_thetas) -> float:
        """``k_c c_i`` from the neighbours' ``theta`` (a mapping by agent number, or a sequence
        in the order of :attr:`neighbours`; missing neighbours are left out)."""
        if neighbour_thetas is None or not self.k_c or not self.neighbours:
            return 0.0
        total = 0.0
        if isinstance(neighbour_thetas, Mapping):
            for j, d, w in zip(self.neighbours, self._delta, self._weight, strict=True):
                if j in neighbour_thetas:
                    total -= w * (theta - float(neighbour_thetas[j]) - d)
        else:
            values = list(neighbour_thetas)
            if len(values) != len(self.neighbours):
                raise CoopGVFError(
                    f"agent {self.agent} has {len(self.neighbours)} neighbours "
                    f"{list(self.neighbours)}; got {len(values)} thetas (or pass a mapping)"
                )
            for v, d, w in zip(values, self._delta, self._weight, strict=True):
                total -= w * (theta - float(v) - d)
        return self.k_c * total

    def _target(self, t: float, target_state):
        h = TIME_STEP
        if isinstance(target_state, tuple | list) and len(target_state) in (2, 3) and np.ndim(
            target_state[0]
        ) == 1:
            zeta = np.asarray(target_state[0], dtype=float)
            zetadot = np.asarray(target_state[1], dtype=float)
            zdd = np.asarray(target_state[2], dtype=float) if len(target_state) == 3 else None
        else:
            zeta = np.asarray(target_state, dtype=float)
            zetadot = np.asarray(self._rate(t, zeta), dtype=float)
            zdd = None
        m = self.kinematics.state_size
        if zeta.shape != (m,) or zetadot.shape != (m,):
            raise CoopGVFError(
                f"the target's state must have {m} entries {self.kinematics.state_names}"
            )
        return zeta, zetadot, zdd, h

    def evaluate(self, t: float, own_state: ArrayLike, theta: float, target_state,
                 neighbour_thetas=None) -> Command:
        """The command at ``theta`` without changing the controller (see :meth:`command`)."""
        own = np.asarray(own_state, dtype=float).reshape(-1)
        if own.shape != (self._own,):
            names = "position" + (" and heading" if self.vehicle.has_heading else "")
            raise CoopGVFError(
                f"own_state of a {self.vehicle.kind} must have {self._own} entries ({names})"
            )
        t = float(t)
        theta = float(theta)
        zeta, zetadot, zdd, h = self._target(t, target_state)
        coupling = self.coupling(theta, neighbour_thetas)
        n = self.dim
        x = own[:n]
        psi = float(own[n]) if self.vehicle.has_heading else 0.0
        if self.compiled:
            zs = np.empty((3, len(zeta)))
            zds = np.empty((3, len(zeta)))
            zs[0], zds[0] = zeta, zetadot
            zs[1] = zeta + h * zetadot
            zs[2] = zeta - h * zetadot
            if zdd is None:
                zds[1] = self._rate(t + h, zs[1])
                zds[2] = self._rate(t - h, zs[2])
            else:
                zs[1] += (0.5 * h * h) * zdd
                zs[2] += (0.5 * h * h) * zdd
                zds[1] = zetadot + h * zdd
                zds[2] = zetadot - h * zdd
            out = self._out
            _command(x, psi, theta, zs, zds, h, *self._arrays, self._fp, self._vp, coupling,
                     out)
            return Command(out[:n].copy(), float(out[n]), float(out[n + 1]), float(out[n + 2]),
                           float(out[n + 3]), float(out[n + 4]), float(out[n + 5]),
                           theta + self.dt * float(out[n + 5]))
        c = self._numpy(t, x, psi, theta, zeta, zetadot, zdd, h, coupling)
        return Command(c["xdot"][0].copy(), float(c["speed"][0]), float(c["omega"][0]),
                       float(c["roll"][0]), float(c["climb"][0]), float(c["psi_d"][0]),
                       float(c["thetadot"][0]), theta + self.dt * float(c["thetadot"][0]))

    def _numpy(self, t, x, psi, theta, zeta, zetadot, zdd, h, coupling) -> dict[str, Any]:
        xs, th = x[None, :], np.array([theta])
        u, chi_theta, dudx, dudth = field_jacobians(self.field, self.transform, xs, th, zeta,
                                                   zetadot, t)
        if zdd is None and isinstance(self.kinematics, Static) and isinstance(
            self.transform, Rigid2D | Rigid3D
        ):
            dudt = np.zeros_like(xs)
        else:
            dudt = field_time_derivative(self.field, self.transform, self._rate, xs, th, zeta,
                                         zetadot, t, zetaddot=zdd, h=h)
        return vehicle_laws(self.params, u, chi_theta, np.array([coupling]), dudx, dudth, dudt,
                            np.array([psi]))

    def command(self, t: float, own_state: ArrayLike, target_state,
                neighbour_thetas=None) -> Command:
        """The command of this agent at time ``t``, and ``theta`` advanced by one step.

        Parameters
        ----------
        t : float
            Time, s (the target's formulas are functions of it).
        own_state : array_like
            The agent's position in ``{I}`` (integrator), and its heading or course after it
            (unicycle: ``(x, y, psi)``; fixed-wing: ``(x, y, z, psi)``).
        target_state : array_like or tuple
            ``zeta``, ``(zeta, zetadot)`` or ``(zeta, zetadot, zetaddot)``.
        neighbour_thetas : mapping or sequence, optional
            The neighbours' ``theta``: ``{j: theta_j}`` by agent number (missing ones are left
            out of the consensus), or in the order of :attr:`neighbours`.

        Returns
        -------
        Command
            ``theta`` is the updated value (``theta + thetadot / rate``), also kept here.
        """
        cmd = self.evaluate(t, own_state, self.theta, target_state, neighbour_thetas)
        self.theta = cmd.theta
        return cmd

    def __repr__(self) -> str:
        return (f"Controller(agent={self.agent}, vehicle={self.vehicle!r}, rate={self.rate:g} "
                f"Hz, neighbours={list(self.neighbours)}, compiled={self.compiled})")
