"""The derived quantities of a run, computed in bounded blocks of samples and agents.

From the stored states (target ``zeta``, positions ``I X`` and ``theta`` at every output time)
a result holds the positions in ``{P}``, the path errors ``|P X - f(theta)|``, the norms of the
extended field ``|chi_P|`` and the coordination errors ``theta_i - theta_j - Delta_ij``.
Computed on the whole ``(n_t, N)`` at once these go through several temporaries of the size
of the run (and ``(n_t, N, n, K)`` ones in the closed-form paths); here they are computed in
blocks of at most :data:`BLOCK_SAMPLES` agent-samples written straight into preallocated
outputs, so the extra memory stays a few megabytes for any run and the work stays in cache.

The numbers are those of :meth:`coopgvf.model.transforms.AbstractTransform.forward_series`,
:func:`coopgvf.model.metrics.path_error`, :meth:`coopgvf.model.field.GuidingField.norm` and
:meth:`coopgvf.model.formation.Formation.edge_errors` on the whole arrays (the tests compare
them to 1e-12): the same functions, applied block by block.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.model.field import GuidingField
    from coopgvf.model.formation import Formation
    from coopgvf.model.transforms import AbstractTransform

__all__ = ["BLOCK_SAMPLES", "blocks", "edge_error_series", "field_series"]

#: Largest number of agent-samples (one agent at one output time) computed together: the
#: temporaries of one block (a few arrays of ``BLOCK_SAMPLES * n`` numbers) fit in cache.
BLOCK_SAMPLES = 1 << 14


def blocks(n_t: int, n: int, size: int = BLOCK_SAMPLES) -> Iterator[tuple[slice, slice]]:
    """``(times, columns)`` slices covering ``(n_t, n)`` in blocks of at most ``size`` entries.

    A block spans whole rows when a row has at most ``size`` entries (several rows at once),
    else one row cut into pieces.

    Examples
    --------
    >>> [(b[0].start, b[0].stop, b[1].start, b[1].stop) for b in blocks(5, 3, 6)]
    [(0, 2, 0, 3), (2, 4, 0, 3), (4, 5, 0, 3)]
    >>> [(b[0].start, b[1].start, b[1].stop) for b in blocks(2, 5, 3)]
    [(0, 0, 3), (0, 3, 5), (1, 0, 3), (1, 3, 5)]
    """
    size = max(1, int(size))
    cols = min(max(n, 1), size)
    rows = max(1, size // cols)
    for r in range(0, n_t, rows):
        for c in range(0, max(n, 1), cols):
            yield slice(r, min(r + rows, n_t)), slice(c, min(c + cols, n))


def field_series(
    field: GuidingField,
    transform: AbstractTransform,
    t: NDArray[np.float64],
    zeta: NDArray[np.float64],
    x: NDArray[np.float64],
    theta: NDArray[np.float64],
    *,
    block: int = BLOCK_SAMPLES,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Positions in ``{P}``, path errors and field norms at every sample of a run.

    Parameters
    ----------
    field : GuidingField
        The field (its path gives ``f(theta)``).
    transform : AbstractTransform
        The map from ``{I}`` to ``{P}``.
    t : ndarray, shape (n_t,)
        Output times, s.
    zeta : ndarray, shape (n_t, m)
        The target's state at those times.
    x : ndarray, shape (n_t, N, n)
        Agent positions in ``{I}`` (a strided view is fine).
    theta : ndarray, shape (n_t, N)
        Virtual coordinates.
    block : int
        Agent-samples per block (see :data:`BLOCK_SAMPLES`).

    Returns
    -------
    position_moving : ndarray, shape (n_t, N, n)
        ``P X = F(I X, zeta, t)``.
    path_error : ndarray, shape (n_t, N)
        ``|P X - f(theta)|``.
    field_norm : ndarray, shape (n_t, N)
        ``|chi_P|`` over all ``n + 1`` components.

    Examples
    --------
    >>> from coopgvf.model.field import GuidingField
    >>> from coopgvf.model.paths import Circle
    >>> from coopgvf.model.transforms import Rigid2D
    >>> xp, err, norm = field_series(GuidingField(Circle(1.0)), Rigid2D(), np.zeros(1),
    ...                              np.zeros((1, 3)), np.array([[[2.0, 0.0]]]), np.zeros((1, 1)))
    >>> xp.tolist(), err.tolist()
    ([[[2.0, 0.0]]], [[1.0]])
    """
    n_t, n_agents, n = x.shape
    t = np.asarray(t, dtype=float)
    x_p = np.empty((n_t, n_agents, n))
    path_error = np.empty((n_t, n_agents))
    field_norm = np.empty((n_t, n_agents))

    def one(rows: slice, cols: slice) -> None:
        xp_b = transform.forward_series(x[rows, cols], zeta[rows], t[rows])
        x_p[rows, cols] = xp_b
        f, d1 = field.path.evaluate_with_derivatives(theta[rows, cols], 1)
        phi = np.subtract(xp_b, f, out=f)
        np.sqrt(_sum_of_squares(phi), out=path_error[rows, cols])
        chi_x, chi_theta = field.components_from_error(phi, d1)
        np.multiply(chi_theta, chi_theta, out=chi_theta)
        chi_theta += _sum_of_squares(chi_x)
        np.sqrt(chi_theta, out=field_norm[rows, cols])

    _each(one, list(blocks(n_t, n_agents, block)), workers(n_t * n_agents))
    return x_p, path_error, field_norm


def workers(n_samples: int) -> int:
    """Threads for ``n_samples`` agent-samples: one for a few blocks, else as the kernel.

    numpy releases the interpreter lock inside its loops, so blocks run in parallel; the
    count is that of the compiled kernel (:func:`coopgvf.engine.compiled_rk4.threads`, which honours
    ``COOPGVF_THREADS``).
    """
    if n_samples < 8 * BLOCK_SAMPLES:
        return 1
    from coopgvf.engine.compiled_rk4 import threads

    return threads(n_samples)


def _each(task, items: list[tuple[slice, slice]], n_workers: int) -> None:
    """``task(*item)`` for every item, in ``n_workers`` threads (errors propagate).

    The threads handle floating-point errors as the caller does (``np.errstate`` is local
    to a thread: a run that blew up must not print warnings from the workers).
    """
    if n_workers <= 1 or len(items) <= 1:
        for item in items:
            task(*item)
        return
    from concurrent.futures import ThreadPoolExecutor

    policy = np.geterr()

    def guarded(*item) -> None:
        with np.errstate(**policy):
            task(*item)

    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for done in [pool.submit(guarded, *item) for item in items]:
            done.result()


def _sum_of_squares(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sum_i v[..., i]**2`` component by component (a short last axis makes numpy slow)."""
    total = np.square(v[..., 0])
    buf = np.empty_like(total)
    for i in range(1, v.shape[-1]):
        total += np.square(v[..., i], out=buf)
    return total


def edge_error_series(
    formation: Formation, theta: NDArray[np.float64], *, block: int = BLOCK_SAMPLES
) -> NDArray[np.float64]:
    """``theta_i - theta_j - Delta_ij`` per edge at every sample, shape ``(n_t, E)``.

    Examples
    --------
    >>> from coopgvf.model.formation import Formation
    >>> form = Formation(2, [(1, 2)], [0.5])
    >>> edge_error_series(form, np.array([[1.0, 0.0], [2.0, 2.0]])).tolist()
    [[0.5], [-0.5]]
    """
    theta = np.asarray(theta, dtype=float)
    n_t, n_edges = theta.shape[0], formation.n_edges
    out = np.empty((n_t, n_edges))
    rows = max(1, block // max(1, n_edges))  # whole rows: edges read agents anywhere
    for r in range(0, n_t, rows):
        out[r : r + rows] = formation.edge_errors(theta[r : r + rows])
    return out
