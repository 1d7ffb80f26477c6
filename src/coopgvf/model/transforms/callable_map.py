"""A user-supplied smooth invertible map with optional derivatives: :class:`CallableTransform`
(finite differences for the derivatives it is not given)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from coopgvf.errors import TransformError
from coopgvf.model.transforms.base import DEFAULT_MAX_CONDITION, AbstractTransform, check_invertible


def _fd_step(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return 1e-6 * np.maximum(1.0, np.abs(x))


class CallableTransform(AbstractTransform):
    """A user-supplied smooth invertible map ``F(x, zeta, t)`` with optional derivatives.

    Parameters
    ----------
    forward : callable
        ``forward(x, zeta, t) -> P X`` for ``x`` of shape ``(..., n)``.
    dim : int
        Dimension ``n``.
    zeta_names : sequence of str
        The names of the entries of ``zeta``.
    jacobian, dzeta, dt : callable, optional
        ``jacobian(x, zeta, t) -> (..., n, n)``; ``dzeta(x, zeta, t) -> (..., n, m)``
        (``dF/dzeta``); ``dt(x, zeta, t) -> (..., n)`` (explicit time dependence). Each one
        missing is computed by central finite differences (about 1e-9 accurate).
    inverse : callable, optional
        ``inverse(xp, zeta, t)``; without it, Newton's method on ``forward``.
    max_condition : float
        Largest accepted condition number of ``J``.

    Examples
    --------
    >>> scale = CallableTransform(lambda x, z, t: x / (1 + 0.5 * t), dim=2)
    >>> np.round(scale.jacobian([1.0, 2.0], [], 2.0), 12)
    array([[0.5, 0. ],
           [0. , 0.5]])
    """

    def __init__(
        self,
        forward: Callable,
        dim: int,
        zeta_names: Sequence[str] = (),
        *,
        jacobian: Callable | None = None,
        dzeta: Callable | None = None,
        dt: Callable | None = None,
        inverse: Callable | None = None,
        max_condition: float = DEFAULT_MAX_CONDITION,
    ):
        if dim < 1:
            raise TransformError(f"dim must be >= 1, got {dim!r}")
        self._f, self._jac, self._dzeta, self._dt, self._inv = forward, jacobian, dzeta, dt, inverse
        self.dim = int(dim)
        self.zeta_names = tuple(zeta_names)
        self.zeta_size = len(self.zeta_names)
        self.max_condition = float(max_condition)

    def forward(self, x, zeta, t=0.0):
        return np.asarray(self._f(np.asarray(x, dtype=float), np.asarray(zeta, float), t), float)

    def jacobian(self, x, zeta, t=0.0):
        x = np.asarray(x, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        if self._jac is not None:
            return np.asarray(self._jac(x, zeta, t), dtype=float)
        h = _fd_step(x)
        cols = []
        for k in range(self.dim):
            e = np.zeros(self.dim)
            e[k] = 1.0
            hk = h[..., k : k + 1]
            cols.append((self.forward(x + hk * e, zeta, t) - self.forward(x - hk * e, zeta, t))
                        / (2 * hk))
        return np.stack(cols, axis=-1)

    def feedforward(self, x, zeta, zetadot, t=0.0):
        x = np.asarray(x, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        zetadot = np.asarray(zetadot, dtype=float)
        if self._dzeta is not None:
            out = np.einsum("...nm,m->...n", np.asarray(self._dzeta(x, zeta, t)), zetadot)
        elif self.zeta_size:
            # directional derivative along zetadot
            h = 1e-6 * max(1.0, float(np.max(np.abs(zeta)))) / max(
                1e-300, float(np.max(np.abs(zetadot))) or 1.0
            )
            ahead = self.forward(x, zeta + h * zetadot, t)
            behind = self.forward(x, zeta - h * zetadot, t)
            out = (ahead - behind) / (2 * h)
        else:
            out = np.zeros_like(x)
        if self._dt is not None:
            out = out + np.asarray(self._dt(x, zeta, t), dtype=float)
        else:
            ht = 1e-6 * max(1.0, abs(t))
            out = out + (self.forward(x, zeta, t + ht) - self.forward(x, zeta, t - ht)) / (2 * ht)
        return out

    def inverse(self, xp, zeta, t=0.0, *, tol: float = 1e-12, max_iter: int = 50):
        xp = np.asarray(xp, dtype=float)
        if self._inv is not None:
            return np.asarray(self._inv(xp, zeta, t), dtype=float)
        x = xp.copy()
        for _ in range(max_iter):
            r = self.forward(x, zeta, t) - xp
            if np.max(np.abs(r), initial=0.0) <= tol * max(1.0, float(np.max(np.abs(xp)))):
                return x
            jac = self.jacobian(x, zeta, t)
            check_invertible(jac, t, self.max_condition)
            x = x - np.linalg.solve(jac, r[..., None])[..., 0]
        raise TransformError(
            f"could not invert the transformation at t = {t:.6g} s: Newton's method did not "
            f"converge in {max_iter} iterations (residual {np.max(np.abs(r)):.3g})"
        )

    def __repr__(self) -> str:
        return f"CallableTransform(dim={self.dim}, zeta_names={self.zeta_names})"
