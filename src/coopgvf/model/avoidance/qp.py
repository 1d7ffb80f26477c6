"""The small quadratic program of one agent, solved exactly by enumerating its active sets.

``min |u - u0|^2`` subject to ``A u >= b`` (the vehicle's bounds in the first ``hard`` rows,
then the barriers) and ``|u| <= radius``. The objective is strictly convex and the feasible
set convex, so the minimiser is unique and is the minimiser of the objective over the surface
of its active constraints: here every set ``S`` of at most ``n`` rows (the affine set
``A_S u = b_S``), and every set of at most ``n - 1`` rows with the sphere ``|u| = radius``
(a circle or a pair of points), gives one or two candidates; the feasible candidate of least
cost is the solution. In 2-D and 3-D with the few neighbours a sensing radius holds this is
cheap and exact (no iteration, no tolerance on optimality). The C core (``cg_qp`` in
``_avoid.h``) enumerates the same candidates in the same order.

When no candidate is feasible the program is infeasible (agents already closer than the
separation, or an obstacle that moves faster than the agent): the fallback is the candidate
within the vehicle's bounds whose worst barrier violation ``max (b_k - a_k u) / |a_k|`` is
least (``u = 0``, braking, among them when the bounds allow it).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["CHANGED", "INFEASIBLE", "TOL", "UNCHANGED", "solve_qp"]

#: The relative tolerance of a constraint: ``a u >= b - TOL (1 + |b| + |a| |u|)``.
TOL = 1e-9
#: Statuses of :func:`solve_qp`: ``u0`` kept, changed, infeasible (the fallback).
UNCHANGED, CHANGED, INFEASIBLE = 0, 1, 2


def _feasible(u, A, b, radius) -> bool:
    nu = math.sqrt(float(u @ u))
    slack = A @ u - b
    tol = TOL * (1.0 + np.abs(b) + np.sqrt(np.sum(A * A, axis=1)) * nu)
    if np.any(slack < -tol):
        return False
    return nu <= radius * (1.0 + TOL)


def _inverse(g: NDArray) -> NDArray | None:
    """The inverse of a Gram matrix of 1 to 3 rows, or None when (nearly) singular."""
    k = len(g)
    if k == 1:
        return None if not g[0, 0] > 0 else np.array([[1.0 / g[0, 0]]])
    if k == 2:
        det = g[0, 0] * g[1, 1] - g[0, 1] * g[1, 0]
        if not det > 1e-12 * g[0, 0] * g[1, 1]:
            return None
        return np.array([[g[1, 1], -g[0, 1]], [-g[1, 0], g[0, 0]]]) / det
    adj = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            r1, r2 = [x for x in range(3) if x != c]
            c1, c2 = [x for x in range(3) if x != r]
            adj[r, c] = (-1) ** (r + c) * (g[r1, c1] * g[r2, c2] - g[r1, c2] * g[r2, c1])
    det = g[0, 0] * adj[0, 0] + g[0, 1] * adj[1, 0] + g[0, 2] * adj[2, 0]
    if not det > 1e-12 * g[0, 0] * g[1, 1] * g[2, 2]:
        return None
    return adj / det


def _null(rows: NDArray) -> NDArray:
    """The unit vector orthogonal to ``n - 1`` rows of dimension ``n`` (2-D or 3-D)."""
    if rows.shape[1] == 2:
        t = np.array([-rows[0, 1], rows[0, 0]])
    else:
        t = np.cross(rows[0], rows[1])
    return t / math.sqrt(float(t @ t))


def _candidates(u0, A, b, radius):
    """The candidates of every active set, in the order of the C core."""
    m, n = A.shape
    ball = math.isfinite(radius)
    for k in range(0, n + 1):
        for S in itertools.combinations(range(m), k):
            if k == 0:
                q, q0 = u0, np.zeros(n)
            else:
                rows, rhs = A[list(S)], b[list(S)]
                inv = _inverse(rows @ rows.T)
                if inv is None:
                    continue
                q = u0 + rows.T @ (inv @ (rhs - rows @ u0))
                q0 = rows.T @ (inv @ rhs)
                yield q
            if not ball or k == n:
                continue
            r2 = radius * radius - float(q0 @ q0)
            if r2 < 0:
                continue
            r = math.sqrt(r2)
            if k == n - 1:
                t = _null(A[list(S)]) if k else None
                if t is None:  # 1-D problems do not occur (n >= 2)
                    continue
                yield q0 + r * t
                yield q0 - r * t
            else:
                w = q - q0
                nw = math.sqrt(float(w @ w))
                if nw > 0:
                    yield q0 + (r / nw) * w


def solve_qp(u0, A, b, radius: float = math.inf, hard: int = 0) -> tuple[NDArray, int]:
    """``argmin |u - u0|^2`` s.t. ``A u >= b``, ``|u| <= radius`` (see the module's notes).

    Parameters
    ----------
    u0 : ndarray, shape (n,)
        The nominal command.
    A, b : ndarray, shapes (m, n), (m,)
        The constraints; the first ``hard`` rows are the vehicle's bounds (kept by the
        fallback), the others barriers. Rows with ``a = 0`` are dropped (unsatisfiable when
        their ``b > 0``: the program is then infeasible).
    radius : float
        Speed bound (inf: none).

    Returns
    -------
    (u, status)
        ``status`` is :data:`UNCHANGED` (``u0`` itself), :data:`CHANGED` or
        :data:`INFEASIBLE` (the fallback).

    Examples
    --------
    >>> u, s = solve_qp(np.array([1.0, 0.0]), np.array([[-1.0, 0.0]]), np.array([-0.5]))
    >>> u.tolist(), s
    ([0.5, 0.0], 1)
    """
    u0 = np.asarray(u0, dtype=float)
    A = np.asarray(A, dtype=float).reshape(-1, len(u0))
    b = np.asarray(b, dtype=float).reshape(-1)
    norms = np.sqrt(np.sum(A * A, axis=1))
    live = norms > 0
    dead = bool(np.any(~live & (b > 0)))
    hard = int(np.count_nonzero(live[:hard]))
    A, b, norms = A[live], b[live], norms[live]
    if not dead and _feasible(u0, A, b, radius):
        return u0, UNCHANGED
    best, cost = None, math.inf
    fallback, worst, fb_cost = np.zeros(len(u0)), math.inf, math.inf
    for c in itertools.chain(_candidates(u0, A, b, radius), [np.zeros(len(u0))]):
        d = c - u0
        e = float(d @ d)
        if not dead and e < cost and _feasible(c, A, b, radius):
            best, cost = c, e
        if best is None and _feasible(c, A[:hard], b[:hard], radius):
            v = float(np.max((b[hard:] - A[hard:] @ c) / norms[hard:], initial=-math.inf))
            if v < worst or (v == worst and e < fb_cost):
                fallback, worst, fb_cost = c, v, e
    if best is not None:
        return best, CHANGED
    return fallback, INFEASIBLE
