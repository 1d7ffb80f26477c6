"""The target's trajectory under fixed-step RK4, computed before the agents'.

The target's kinematics do not depend on the agents, so the compiled RK4 engine
(:mod:`coopgvf.engine.compiled_rk4`) computes every RK4 stage of the target over the whole run
first,
then steps the agents reading them. This is that first part: :func:`target_rk4` returns the
stage states and rates of every step; kinematics whose RK4 has a closed form over all steps
(:class:`~coopgvf.model.targets.Unicycle`, :class:`~coopgvf.model.targets.Aircraft`) are computed
with whole-array operations (the same operations as stepping, in the same order), any other
by stepping :meth:`~coopgvf.model.targets.AbstractKinematics.derivative`
(:func:`stepped_rk4`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.rotations import body_to_inertial_zyx, euler_rates_zyx
from coopgvf.model.targets import AbstractKinematics, Aircraft, Unicycle

__all__ = ["RK4Stages", "stepped_rk4", "target_rk4"]


@dataclass(frozen=True)
class RK4Stages:
    """The target's RK4 over a run: stage states ``zs`` and derivatives ``ks`` of shape
    ``(n, 4, m)`` (``n`` steps done), the states after each step ``states (n + 1, m)``, and
    the error that stopped it early (else None)."""

    zs: NDArray[np.float64]
    ks: NDArray[np.float64]
    states: NDArray[np.float64]
    error: CoopGVFError | None


def target_rk4(kinematics: AbstractKinematics, step: float, n_steps: int) -> RK4Stages:
    """Classical RK4 of the target alone, from ``t = 0`` with ``n_steps`` steps of ``step``.

    A :class:`~coopgvf.model.targets.Unicycle` or :class:`~coopgvf.model.targets.Aircraft` (or a
    subclass that keeps its ``derivative``) uses its closed form over all steps; any other
    kinematics is stepped (:func:`stepped_rk4`). When the kinematics raise (pitch reaching
    ``+-pi/2``) the stages stop at the step that failed and ``error`` holds the exception.

    Examples
    --------
    >>> from coopgvf.model.targets import Unicycle
    >>> run = target_rk4(Unicycle([0.0, 0.0], 0.0, 1.0, 0.0), 0.5, 4)
    >>> run.states[:, 0].tolist()
    [0.0, 0.5, 1.0, 1.5, 2.0]
    """
    kind = type(kinematics)
    if isinstance(kinematics, Unicycle) and kind.derivative is Unicycle.derivative:
        return _unicycle_rk4(kinematics, step, n_steps)
    if isinstance(kinematics, Aircraft) and kind.derivative is Aircraft.derivative:
        return _aircraft_rk4(kinematics, step, n_steps)
    return stepped_rk4(kinematics, step, n_steps)


def stepped_rk4(kinematics: AbstractKinematics, step: float, n_steps: int) -> RK4Stages:
    """Classical RK4 of the target alone, stepping ``kinematics.derivative`` from ``t = 0``
    with ``n_steps`` steps of ``step`` (what :func:`target_rk4` does for any kinematics
    without a closed form; the tests compare the closed forms with it).

    Examples
    --------
    >>> from coopgvf.model.targets import Static
    >>> run = stepped_rk4(Static([1.0, 2.0]), 0.1, 3)
    >>> run.zs.shape, run.states[-1].tolist(), run.error
    ((3, 4, 3), [1.0, 2.0, 0.0], None)
    """
    h = float(step)
    m = kinematics.state_size
    zs = np.empty((n_steps, 4, m))
    ks = np.empty((n_steps, 4, m))
    states = np.empty((n_steps + 1, m))
    z = kinematics.initial_state().astype(float)
    states[0] = z
    deriv = kinematics.derivative
    for s in range(n_steps):
        t = s * h
        try:
            k1 = deriv(t, z)
            z2 = z + 0.5 * h * k1
            k2 = deriv(t + 0.5 * h, z2)
            z3 = z + 0.5 * h * k2
            k3 = deriv(t + 0.5 * h, z3)
            z4 = z + h * k3
            k4 = deriv(t + h, z4)
        except CoopGVFError as err:
            return RK4Stages(zs[:s], ks[:s], states[: s + 1], err)
        zs[s] = z, z2, z3, z4
        ks[s] = k1, k2, k3, k4
        z = z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        states[s + 1] = z
    return RK4Stages(zs, ks, states, None)


def _unicycle_rk4(kin: Unicycle, step: float, n_steps: int) -> RK4Stages:
    """RK4 over all steps at once: ``psi`` depends on time only, and ``x``, ``y`` on time
    and ``psi``, so every stage follows from the inputs at the stage times and two
    running sums (the same operations as stepping, in the same order).
    """
    h = float(step)
    t = np.arange(n_steps) * h
    try:
        v1, w1 = kin.speed.values(t), kin.turn_rate.values(t)
        vm, wm = kin.speed.values(t + 0.5 * h), kin.turn_rate.values(t + 0.5 * h)
        v4, w4 = kin.speed.values(t + h), kin.turn_rate.values(t + h)
    except CoopGVFError:  # find the step where it fails, as stepping does
        return stepped_rk4(kin, step, n_steps)
    x0, y0 = kin.position
    psi = np.empty(n_steps + 1)
    psi[0] = kin.heading
    psi[1:] = (h / 6.0) * (w1 + 2.0 * wm + 2.0 * wm + w4)
    psi = np.cumsum(psi)  # psi_{s+1} = psi_s + increment, left to right
    p = psi[:-1]
    stage_psi = (p, p + 0.5 * h * w1, p + 0.5 * h * wm, p + h * wm)
    speeds = (v1, vm, vm, v4)
    kx = [v * np.cos(a) for v, a in zip(speeds, stage_psi, strict=True)]
    ky = [v * np.sin(a) for v, a in zip(speeds, stage_psi, strict=True)]
    xs = np.empty(n_steps + 1)
    ys = np.empty(n_steps + 1)
    xs[0], ys[0] = x0, y0
    xs[1:] = (h / 6.0) * (kx[0] + 2.0 * kx[1] + 2.0 * kx[2] + kx[3])
    ys[1:] = (h / 6.0) * (ky[0] + 2.0 * ky[1] + 2.0 * ky[2] + ky[3])
    xs, ys = np.cumsum(xs), np.cumsum(ys)
    x, y = xs[:-1], ys[:-1]
    zs = np.empty((n_steps, 4, 3))
    ks = np.empty((n_steps, 4, 3))
    weights = (0.0, 0.5 * h, 0.5 * h, h)
    for j in range(4):
        prev = (kx[j - 1], ky[j - 1]) if j else (0.0, 0.0)
        zs[:, j, 0] = x + weights[j] * prev[0]
        zs[:, j, 1] = y + weights[j] * prev[1]
        zs[:, j, 2] = stage_psi[j]
        ks[:, j, 0], ks[:, j, 1] = kx[j], ky[j]
    ks[:, :, 2] = np.stack([w1, wm, wm, w4], axis=1)
    states = np.stack([xs, ys, psi], axis=1)
    return RK4Stages(zs, ks, states, None)


def _aircraft_rk4(kin: Aircraft, step: float, n_steps: int) -> RK4Stages:
    """RK4 with the attitude stepped alone and the position summed over all steps.

    The attitude's ODE involves only the attitude and the body rates, and the position's
    rate only the attitude and the body velocity: the attitude is stepped (its ODE is
    nonlinear), then every position stage follows from the attitude stages with one
    batched rotation and a running sum (the same operations as stepping the whole state).
    """
    h = float(step)
    t = np.arange(n_steps) * h
    try:
        grids = (t, t + 0.5 * h, t + h)
        uvw = [np.stack([f.values(g) for f in kin.body_velocity], axis=-1) for g in grids]
        pqr = [np.stack([f.values(g) for f in kin.body_rates], axis=-1) for g in grids]
    except CoopGVFError:  # find the step where it fails, as stepping does
        return stepped_rk4(kin, step, n_steps)
    stage_uvw = np.stack([uvw[0], uvw[1], uvw[1], uvw[2]], axis=1)  # (n, 4, 3)
    stage_pqr = (pqr[0], pqr[1], pqr[1], pqr[2])
    att_z = np.empty((n_steps, 4, 3))
    att_k = np.empty((n_steps, 4, 3))
    att = np.empty((n_steps + 1, 3))
    a = kin.attitude.astype(float)
    att[0] = a
    n, error = n_steps, None
    for s in range(n_steps):
        try:
            k1 = euler_rates_zyx(a, stage_pqr[0][s])
            a2 = a + 0.5 * h * k1
            k2 = euler_rates_zyx(a2, stage_pqr[1][s])
            a3 = a + 0.5 * h * k2
            k3 = euler_rates_zyx(a3, stage_pqr[2][s])
            a4 = a + h * k3
            k4 = euler_rates_zyx(a4, stage_pqr[3][s])
        except CoopGVFError as err:
            n, error = s, err
            break
        att_z[s] = a, a2, a3, a4
        att_k[s] = k1, k2, k3, k4
        a = a + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        att[s + 1] = a
    rot = body_to_inertial_zyx(att_z[:n])  # (n, 4, 3, 3)
    kx = np.matmul(rot, stage_uvw[:n, :, :, None])[..., 0]  # (n, 4, 3)
    pos = np.empty((n + 1, 3))
    pos[0] = kin.position
    pos[1:] = (h / 6.0) * (kx[:, 0] + 2.0 * kx[:, 1] + 2.0 * kx[:, 2] + kx[:, 3])
    pos = np.cumsum(pos, axis=0)  # X_{s+1} = X_s + increment, step after step
    x = pos[:-1]
    zs = np.empty((n, 4, 6))
    zs[:, :, 3:] = att_z[:n]
    zs[:, 0, :3] = x
    zs[:, 1, :3] = x + 0.5 * h * kx[:, 0]
    zs[:, 2, :3] = x + 0.5 * h * kx[:, 1]
    zs[:, 3, :3] = x + h * kx[:, 2]
    ks = np.concatenate([kx, att_k[:n]], axis=-1)
    states = np.concatenate([pos, att[: n + 1]], axis=-1)
    return RK4Stages(zs, ks, states, error)
