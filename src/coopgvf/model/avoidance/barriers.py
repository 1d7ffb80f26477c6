"""The safety filter of a whole swarm: each agent's barriers, and its program solved.

Every agent ``i`` steers a point ``p_i``: its position (an integrator) or the point
``x_i + l e(psi_i)`` a distance ``l`` (the look-ahead) ahead of a unicycle, whose velocity
``pdot = v e + l omega e_perp`` is any vector of the plane (the near-identity map of the
reference). Its program (:func:`coopgvf.model.avoidance.qp.solve_qp`) keeps

- each neighbour ``j`` closer than the sensing radius:
  ``h_ij = |p_i - p_j|^2 - D_ij^2``, ``D_ij = D + l_i + l_j``, with half of the pair's
  ``dh/dt >= -gamma h`` (Wang et al.'s split): ``2 (p_i - p_j) . pdot_i >= -gamma h_ij / 2``.
  The neighbour's constraint is the same with ``p_j - p_i``; the two add up to
  ``dh_ij/dt >= -gamma h_ij`` whatever each agent chooses, so that
  ``|x_i - x_j| >= |p_i - p_j| - l_i - l_j >= D``. ``pdot = 0`` meets every pair constraint
  while ``h >= 0``, so the program of an integrator, or of a unicycle with ``v_min = 0``,
  among static obstacles is always feasible. (Splitting about the pair's mean nominal
  velocity instead slows a formation less but can make a program infeasible: measured on
  the hostile starts of the tests, 22 % of agent-steps, and the separation was lost);
- each obstacle (centre ``c``, moving at ``cdot``, radius ``r``):
  ``h = |p_i - c|^2 - (r + D / 2 + l_i)^2`` and ``2 (p_i - c) . (pdot_i - cdot) >= -gamma h``;
- the vehicle's bounds: ``|pdot| <= v_max`` (an integrator); ``v_min <= e . pdot <= v_max``
  and ``|e_perp . pdot| <= l omega_max`` (a unicycle: its speed range and turn limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coopgvf.model.avoidance.config import Avoidance
from coopgvf.model.avoidance.grid import neighbour_pairs
from coopgvf.model.avoidance.qp import UNCHANGED, solve_qp

__all__ = ["HARD_ROWS", "FilterResult", "filter_points", "obstacle_motion", "unicycle_rows"]

#: Rows of vehicle bounds per agent (zero rows where a bound is absent).
HARD_ROWS = 4


@dataclass
class FilterResult:
    """The filtered point velocities ``(N, n)`` and each agent's status (``qp`` statuses)."""

    velocity: NDArray[np.float64]
    status: NDArray[np.int64]


def unicycle_rows(psi, v_lo, v_hi, w_max, look) -> tuple[NDArray, NDArray]:
    """The bounds of unicycles on ``pdot``: rows ``(N, 4, 2)`` and right sides ``(N, 4)``.

    ``e . pdot >= v_lo``, ``-e . pdot >= -v_hi``, ``+-e_perp . pdot >= -l w_max``; a row is
    zero where its bound is infinite.
    """
    psi = np.asarray(psi, dtype=float)
    e = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    ep = np.stack([-np.sin(psi), np.cos(psi)], axis=-1)
    A = np.stack([e, -e, ep, -ep], axis=1)
    lw = np.asarray(look, dtype=float) * np.asarray(w_max, dtype=float)
    b = np.stack([np.asarray(v_lo, float) + 0 * psi, -np.asarray(v_hi, float) + 0 * psi,
                  -lw + 0 * psi, -lw + 0 * psi], axis=1)
    off = ~np.isfinite(b)
    A[off] = 0.0
    b[off] = 0.0
    return A, b


def obstacle_motion(av: Avoidance, transform, zeta, zetadot, t: float):
    """The obstacles' centres and velocities in ``{I}`` at ``t``, ``(K, n)`` each."""
    c, _, moving = av.obstacle_rows(transform.dim)
    v = np.zeros_like(c)
    if np.any(moving):
        ci = transform.inverse(c[moving], zeta, t)
        c = c.copy()
        c[moving] = ci
        v[moving] = transform.to_inertial(ci, zeta, zetadot, np.zeros_like(ci), t)
    return c, v


def filter_points(av: Avoidance, p: NDArray, w0: NDArray, look: NDArray, radius: NDArray,
                  hard_A: NDArray, hard_b: NDArray, centers: NDArray,
                  velocities: NDArray, pairs: NDArray | None = None) -> FilterResult:
    """Filter the nominal point velocities ``w0 (N, n)`` of the points ``p (N, n)``.

    Parameters
    ----------
    look : ndarray, shape (N,)
        Each agent's look-ahead (0 for integrators).
    radius : ndarray, shape (N,)
        Each agent's speed bound on ``|pdot|`` (inf: none).
    hard_A, hard_b : ndarray, shapes (N, HARD_ROWS, n), (N, HARD_ROWS)
        The vehicles' other bounds (:func:`unicycle_rows`; zero rows: none).
    centers, velocities : ndarray, shape (K, n)
        The obstacles in ``{I}`` (:func:`obstacle_motion`).
    pairs : ndarray, shape (M, 2), optional
        The ordered pairs ``(i, j)`` within the sensing radius, sorted by ``i`` then ``j``
        (default: every one, :func:`~coopgvf.model.avoidance.grid.neighbour_pairs`); the
        on-board controller gives its own agent's only.
    """
    p = np.asarray(p, dtype=float)
    w0 = np.asarray(w0, dtype=float)
    N, n = p.shape
    D, g = av.separation, av.gamma
    _, radii, _ = av.obstacle_rows(n)
    if pairs is None:
        pairs = neighbour_pairs(p, av.sensing_radius)
    i, j = pairs[:, 0], pairs[:, 1]
    d = p[i] - p[j]
    dij = D + look[i] + look[j]
    pa = 2.0 * d
    pb = -0.5 * g * (np.sum(d * d, axis=1) - dij * dij)
    # obstacles: (N, K)
    do = p[:, None, :] - centers[None, :, :]
    ro = radii[None, :] + 0.5 * D + look[:, None]
    oa = 2.0 * do
    ob = -g * (np.sum(do * do, axis=2) - ro * ro) + 2.0 * np.sum(do * velocities[None], axis=2)
    # agents whose nominal command meets every barrier need no program
    bad = np.zeros(N, dtype=bool)
    np.logical_or.at(bad, i, np.sum(pa * w0[i], axis=1) < pb)
    if len(centers):
        bad |= np.any(np.sum(oa * w0[:, None, :], axis=2) < ob, axis=1)
    out = w0.copy()
    status = np.full(N, UNCHANGED, dtype=np.int64)
    starts = np.searchsorted(i, np.arange(N + 1))
    for k in np.flatnonzero(bad):
        s, e = starts[k], starts[k + 1]
        A = np.concatenate([hard_A[k], pa[s:e], oa[k]])
        b = np.concatenate([hard_b[k], pb[s:e], ob[k]])
        out[k], status[k] = solve_qp(w0[k], A, b, float(radius[k]), HARD_ROWS)
    return FilterResult(out, status)
