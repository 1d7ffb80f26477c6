"""The non-singular guiding vector field in ``{P}`` and its inertial command.

Implements docs/theory.md section 3 (Yao et al. 2021 form, as used by the paper). With
``phi = P X - f(theta)``, ``K = diag(k)``, ``V = 1/2 sum k_i phi_i^2`` and ``s = +-(-1)^n``::

    wedge     = s (f'(theta), 1)                          in R^(n+1)
    grad_xi V = (K phi, -sum_i k_i phi_i f_i'(theta))
    chi_P     = wedge - G grad_xi V,    G = diag(g_x, g)
    chi_x     = s f' - G_x K phi
    chi_theta = s + g sum_i k_i phi_i f_i'

``chi_P`` never vanishes: ``chi_x = 0`` forces ``K phi = s G_x^-1 f'`` and then
``chi_theta = s (1 + g sum f_i'^2 / g_xi) != 0``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.paths.base import AbstractPath
from coopgvf.model.transforms import AbstractTransform

__all__ = ["GuidingField", "inertial_command"]


def _gains(value, n: int, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise CoopGVFError(f"{name} must be one number or {n} numbers, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise CoopGVFError(f"{name} must be finite and > 0 (positive definite), got {value!r}")
    return arr


class GuidingField:
    """The extended (``n+1``-dimensional) non-singular guiding vector field of a path.

    Parameters
    ----------
    path : AbstractPath
        The desired path ``f(theta)`` in ``{P}``.
    k : float or sequence of float
        Gains ``k_1..k_n > 0`` of ``V = 1/2 sum k_i phi_i^2`` (one number: the same for all).
    g : float
        Last entry of ``G``: weight of the gradient on ``theta``. The paper's sufficient
        condition for coordination is ``0 < g <= 1`` (docs/theory.md section 5); larger values are
        allowed and still converge in practice.
    g_x : float or sequence of float
        First ``n`` entries of ``G`` (default 1, as in the paper).
    direction : {+1, -1}
        Travel direction relative to the paper's sign ``(-1)^n``; ``s = direction (-1)^n``.

    Examples
    --------
    The paper's 2-D field on the ellipse ``(2 cos theta, sin theta)``:

    >>> from coopgvf.model.paths import Ellipse
    >>> fld = GuidingField(Ellipse(2.0, 1.0), k=1.0)
    >>> np.round(fld.extended([2.0, 0.0], 0.0), 12) + 0.0   # on the path: pure tangent
    array([0., 1., 1.])
    """

    def __init__(
        self,
        path: AbstractPath,
        k: float | Sequence[float] = 1.0,
        g: float = 1.0,
        g_x: float | Sequence[float] = 1.0,
        direction: int = 1,
    ):
        if not isinstance(path, AbstractPath):
            raise CoopGVFError(f"path must be an AbstractPath, got {type(path).__name__}")
        if direction not in (1, -1):
            raise CoopGVFError(f"direction must be +1 or -1, got {direction!r}")
        self.path = path
        self.dim = path.dim
        self.k = _gains(k, self.dim, "k")
        self.g = float(_gains(g, 1, "g")[0])
        self.g_x = _gains(g_x, self.dim, "g_x")
        self.direction = int(direction)
        self.sign = float(direction * (-1) ** self.dim)

    # -- pieces ---------------------------------------------------------------------------
    def phi(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``phi = P X - f(theta)``, shape ``(..., n)``."""
        return np.asarray(x_p, dtype=float) - self.path.evaluate(theta)

    def lyapunov(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``V = 1/2 sum_i k_i phi_i^2``, shape ``(...)``."""
        p = self.phi(x_p, theta)
        return 0.5 * np.sum(self.k * p**2, axis=-1)

    def grad_lyapunov(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``grad_xi V = (K phi, -sum k_i phi_i f_i')``, shape ``(..., n+1)``."""
        p = self.phi(x_p, theta)
        d1 = self.path.derivative(theta, 1)
        kp = self.k * p
        return np.concatenate([kp, -np.sum(kp * d1, axis=-1, keepdims=True)], axis=-1)

    def wedge(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``s (f'(theta), 1)``: orthogonal to every ``grad_xi phi_i``, shape ``(..., n+1)``."""
        d1 = self.path.derivative(theta, 1)
        ones = np.ones(d1.shape[:-1] + (1,))
        return self.sign * np.concatenate([d1, ones], axis=-1)

    # -- the field ------------------------------------------------------------------------
    def components(
        self, x_p: ArrayLike, theta: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(chi_x, chi_theta)`` with shapes ``(..., n)`` and ``(...)``."""
        theta = np.asarray(theta, dtype=float)
        f, d1 = self.path.evaluate_with_derivatives(theta, 1)
        return self.components_from_error(np.asarray(x_p, dtype=float) - f, d1)

    def components_from_error(
        self, phi: NDArray[np.float64], d1: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(chi_x, chi_theta)`` from ``phi = P X - f(theta)`` and ``f'(theta)``, ``(..., n)``.

        What :meth:`components` computes once ``f`` and ``f'`` are known (the outputs of a
        run reuse ``phi`` for the path error).
        """
        phi, d1 = np.broadcast_arrays(phi, d1)
        chi_x = np.empty(phi.shape)
        dot = np.zeros(phi.shape[:-1])
        # component by component on arrays the shape of theta (short inner axes are slow)
        for i in range(self.dim):
            kp = self.k[i] * phi[..., i]
            chi_x[..., i] = self.sign * d1[..., i] - self.g_x[i] * kp
            kp *= d1[..., i]
            dot += kp
        chi_theta = self.sign + self.g * dot
        return chi_x, chi_theta

    def extended(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``chi_P = wedge - G grad_xi V``, shape ``(..., n+1)``."""
        chi_x, chi_theta = self.components(x_p, theta)
        return np.concatenate([chi_x, chi_theta[..., None]], axis=-1)

    def __call__(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        return self.extended(x_p, theta)

    def norm(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``|chi_P|`` over all ``n+1`` components, shape ``(...)``."""
        return np.linalg.norm(self.extended(x_p, theta), axis=-1)

    def jacobian(self, x_p: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
        """``d chi_P / d(P X, theta)``, shape ``(..., n+1, n+1)`` (rows: components of chi).

        Used by heading controllers of robots that cannot move sideways::

            d chi_x / dX         = -G_x K
            d chi_x / dtheta     = s f'' + G_x K f'
            d chi_theta / dX     = g K f'
            d chi_theta / dtheta = g sum_i k_i (phi_i f_i'' - f_i'^2)
        """
        theta = np.asarray(theta, dtype=float)
        f, d1, d2 = self.path.evaluate_with_derivatives(theta, 2)
        p = np.asarray(x_p, dtype=float) - f
        n = self.dim
        out = np.zeros(p.shape[:-1] + (n + 1, n + 1))
        out[..., :n, :n] = np.diag(-self.g_x * self.k)
        out[..., :n, n] = self.sign * d2 + self.g_x * self.k * d1
        out[..., n, :n] = self.g * self.k * d1
        out[..., n, n] = self.g * np.sum(self.k * (p * d2 - d1**2), axis=-1)
        return out

    def __repr__(self) -> str:
        return (
            f"GuidingField({self.path!r}, k={self.k.tolist()}, g={self.g}, "
            f"g_x={self.g_x.tolist()}, direction={self.direction})"
        )


def inertial_command(
    field: GuidingField,
    transform: AbstractTransform,
    x: ArrayLike,
    theta: ArrayLike,
    zeta: ArrayLike,
    zetadot: ArrayLike,
    t: float = 0.0,
    coordination: ArrayLike | None = None,
    k_c: float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The command ``(I Xdot, thetadot)`` that makes ``P Xdot = chi_x`` in a moving frame.

    Implements docs/theory.md section 4 (the paper's ``chi_mpf`` plus ``chi_cr``)::

        I Xdot   = J^-1 (chi_x(P X, theta) - dF/dzeta zetadot - dF/dt)
        thetadot = chi_theta(P X, theta) + k_c c

    Parameters
    ----------
    field : GuidingField
        The field in ``{P}``.
    transform : AbstractTransform
        The map ``{I} -> {P}``.
    x : array_like, shape (..., n)
        Robot positions in ``{I}``.
    theta : array_like, shape (...)
        Their virtual coordinates.
    zeta, zetadot : array_like, shape (m,)
        The target's state and its time derivative.
    t : float
        Time, seconds (used by transformations that depend on time explicitly).
    coordination : array_like, shape (...), optional
        The consensus term ``c_i`` (see :meth:`coopgvf.model.formation.Formation.consensus`).
    k_c : float
        Coordination gain.

    Returns
    -------
    velocity : ndarray, shape (..., n)
        ``I Xdot``.
    thetadot : ndarray, shape (...)
        ``chi_theta`` plus the coordination term.

    Examples
    --------
    >>> from coopgvf.model.paths import Ellipse
    >>> from coopgvf.model.transforms import Rigid2D
    >>> u, w = inertial_command(GuidingField(Ellipse(2, 1)), Rigid2D(), [2.0, 0.0], 0.0,
    ...                         [0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    >>> np.round(u, 12) + 0.0, round(float(w), 12)   # tangent plus the target's velocity
    (array([1., 1.]), 1.0)
    """
    x = np.asarray(x, dtype=float)
    x_p = transform.forward(x, zeta, t)
    chi_x, chi_theta = field.components(x_p, theta)
    velocity = transform.to_inertial(x, zeta, zetadot, chi_x, t)
    if coordination is not None:
        chi_theta = chi_theta + k_c * np.asarray(coordination, dtype=float)
    return velocity, chi_theta
