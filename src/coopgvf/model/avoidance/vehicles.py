"""The filter applied to vehicles' commands: integrators directly, unicycles by the point ahead.

An integrator's point is its position and its command ``pdot = xdot``. A unicycle steers the
point ``p = x + l e(psi)``: the law's ``(v, omega)`` is the point velocity
``pdot0 = v e + l omega e_perp``; the filtered ``pdot`` is flown as ``v = e . pdot``,
``omega = e_perp . pdot / l`` (exact: the map is invertible for ``l > 0``). Fixed-wing agents
are not filtered (:func:`check_models` refuses them).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance.barriers import HARD_ROWS, filter_points, unicycle_rows
from coopgvf.model.avoidance.config import Avoidance

__all__ = ["check_models", "filter_commands", "points"]

_INTEGRATOR, _UNICYCLE = 0, 1


def check_models(codes) -> None:
    """Refuse agents the filter cannot steer (fixed-wing aircraft)."""
    bad = np.flatnonzero(~np.isin(np.asarray(codes), (_INTEGRATOR, _UNICYCLE)))
    if len(bad):
        raise CoopGVFError(
            f"avoidance: agent {bad[0] + 1} is a fixed-wing aircraft; the safety filter steers "
            "integrator and unicycle agents only (fixed-wing avoidance is not implemented)")


def _look(av: Avoidance, codes) -> NDArray[np.float64]:
    return np.where(np.asarray(codes) == _UNICYCLE, av.lookahead, 0.0)


def points(av: Avoidance, x: NDArray, psi: NDArray | None, codes) -> NDArray[np.float64]:
    """The points the filter steers, ``(N, n)``: ``x``, or ``x + l e(psi)`` for unicycles."""
    x = np.asarray(x, dtype=float)
    if psi is None:
        return x
    look = _look(av, codes)
    uni = look > 0
    p = x.copy()
    p[uni, 0] += look[uni] * np.cos(psi[uni])
    p[uni, 1] += look[uni] * np.sin(psi[uni])
    return p


def filter_commands(av: Avoidance, x: NDArray, xdot: NDArray, centers: NDArray,
                    velocities: NDArray, *, params=None, psi: NDArray | None = None,
                    omega: NDArray | None = None, pairs: NDArray | None = None):
    """Filter the commands of every agent; returns ``(xdot, omega, status)``.

    Parameters
    ----------
    x, xdot : ndarray, shape (N, n)
        Positions and the vehicle laws' velocities.
    centers, velocities : ndarray, shape (K, n)
        The obstacles in ``{I}``.
    params : VehicleParams, optional
        The agents' models (None: unlimited integrators).
    psi, omega : ndarray, shape (N,), optional
        Headings and turn-rate commands (NaN for integrators).
    pairs : ndarray, shape (M, 2), optional
        The pairs within the sensing radius (:func:`~coopgvf.model.avoidance.filter_points`;
        default: every one).
    """
    x = np.asarray(x, dtype=float)
    N, n = x.shape
    codes = np.zeros(N, dtype=np.int64) if params is None else params.code
    look = _look(av, codes)
    radius = np.full(N, np.inf) if params is None else np.where(codes == _INTEGRATOR,
                                                                params.v_hi, np.inf)
    hard_A = np.zeros((N, HARD_ROWS, n))
    hard_b = np.zeros((N, HARD_ROWS))
    uni = look > 0
    w0 = np.array(xdot, dtype=float)
    p = points(av, x, psi, codes)
    if np.any(uni):
        ps = psi[uni]
        e = np.stack([np.cos(ps), np.sin(ps)], axis=-1)
        ep = np.stack([-np.sin(ps), np.cos(ps)], axis=-1)
        v = np.sum(w0[uni] * e, axis=1)
        w0[uni] = v[:, None] * e + (look[uni] * omega[uni])[:, None] * ep
        lo = np.where(params.const[uni], params.v_const[uni], params.v_lo[uni])
        hi = np.where(params.const[uni], params.v_const[uni], params.v_hi[uni])
        hard_A[uni], hard_b[uni] = unicycle_rows(ps, lo, hi, params.w_max[uni], look[uni])
    res = filter_points(av, p, w0, look, radius, hard_A, hard_b, centers, velocities, pairs)
    out_x = res.velocity.copy()
    out_w = None if omega is None else np.array(omega, dtype=float)
    changed = res.status != 0
    sel = uni & changed
    if np.any(sel):
        ps = psi[sel]
        e = np.stack([np.cos(ps), np.sin(ps)], axis=-1)
        ep = np.stack([-np.sin(ps), np.cos(ps)], axis=-1)
        w = res.velocity[sel]
        v = np.sum(w * e, axis=1)
        out_x[sel] = v[:, None] * e
        out_w[sel] = np.sum(w * ep, axis=1) / look[sel]
    keep = ~changed
    out_x[keep] = xdot[keep]  # unchanged commands exactly as the laws gave them
    return out_x, out_w, res.status
