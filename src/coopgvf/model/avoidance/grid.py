"""Neighbour search by a uniform grid: every pair closer than a radius, in O(N).

The space is cut into cubes of side ``radius``; an agent's neighbours are in its own cell and
the ``3^n - 1`` cells around it. Cells are found by a hash of their integer coordinates
(wrapping 64-bit arithmetic, so that any spread of positions works) and a sort; a candidate is
kept only when its cell is exactly the one looked for (a hash collision adds no pair and no
pair is found twice) and its distance is below the radius. The compiled core does the same in
C (``cg_grid_*`` in ``_avoid.h``) with cells of twice the radius, of which a point's neighbours
are in the ``2^n`` on its side of its cell's middle; the pairs are the same, and a test
compares the two at random states.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import CoopGVFError

__all__ = ["CELL_LIMIT", "HASH", "cells", "neighbour_pairs"]

#: Multipliers of the cell hash (``sum_a c_a HASH[a]`` in wrapping int64; ``_avoid.h``).
HASH = (1, 73856093, 19349663)
#: Largest |coordinate| / radius: beyond it a cell's integer coordinate is not exact.
CELL_LIMIT = 2.0**52


def cells(points: NDArray[np.float64], radius: float) -> NDArray[np.int64]:
    """Integer cell coordinates ``floor(p / radius)``, shape ``(N, n)``.

    Raises
    ------
    CoopGVFError
        When a point is not finite or so far out that its cell is not exact.
    """
    q = np.floor(np.asarray(points, dtype=float) / radius)
    if not np.all(np.abs(q) < CELL_LIMIT):
        raise CoopGVFError(
            f"avoidance: a position is not finite or farther than {CELL_LIMIT:.3g} sensing radii "
            "from the origin")
    return q.astype(np.int64)


def _keys(c: NDArray[np.int64]) -> NDArray[np.int64]:
    with np.errstate(over="ignore"):
        key = np.zeros(len(c), dtype=np.int64)
        for a in range(c.shape[1]):
            key = key + c[:, a] * np.int64(HASH[a])
    return key


def neighbour_pairs(points: NDArray[np.float64], radius: float) -> NDArray[np.int64]:
    """Every ordered pair ``(i, j)``, ``i != j``, with ``|p_i - p_j| < radius``.

    Parameters
    ----------
    points : ndarray, shape (N, n)
    radius : float

    Returns
    -------
    ndarray, shape (M, 2)
        Sorted by ``i``, then ``j``.

    Examples
    --------
    >>> neighbour_pairs(np.array([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]]), 1.0).tolist()
    [[0, 1], [1, 0]]
    """
    p = np.asarray(points, dtype=float)
    n_pts, n = p.shape
    c = cells(p, radius)
    key = _keys(c)
    order = np.argsort(key, kind="stable")
    sorted_keys = key[order]
    found = []
    for off in itertools.product((-1, 0, 1), repeat=n):
        cq = c + np.array(off, dtype=np.int64)
        kq = _keys(cq)
        lo = np.searchsorted(sorted_keys, kq, side="left")
        hi = np.searchsorted(sorted_keys, kq, side="right")
        counts = hi - lo
        total = int(counts.sum())
        if total == 0:
            continue
        i = np.repeat(np.arange(n_pts), counts)
        start = np.repeat(lo - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
        j = order[np.arange(total) + start]
        d = p[i] - p[j]
        keep = (i != j) & np.all(c[j] == cq[i], axis=1) & (np.sum(d * d, axis=1) < radius**2)
        found.append(np.stack([i[keep], j[keep]], axis=1))
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.concatenate(found)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
