"""Transformations ``P X = F(I X, zeta, t)`` from the inertial frame to the moving frame.

The field is designed in ``{P}``; a robot moves in ``{I}``. Differentiating
``P X = F(I X, zeta(t), t)`` gives ``P Xdot = J I Xdot + dF/dzeta zetadot + dF/dt`` with
``J = dF/d(I X)``, so asking ``P Xdot = chi_x`` gives the inertial command (math.md section 4)::

    I Xdot = J^-1 (chi_x - feedforward),   feedforward = dF/dzeta zetadot + dF/dt

Every transformation here implements :class:`AbstractTransform`; arrays of points have shape
``(..., n)`` and ``zeta`` is the target's state vector (one target, shape ``(m,)``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import SingularJacobianError, TransformError
from coopgvf.model.formula import Formula
from coopgvf.model.rotations import body_rates_from_euler_rates, body_to_inertial_zyx, rotation_2d

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "AbstractTransform",
    "CallableTransform",
    "ExpressionTransform",
    "Rigid2D",
    "Rigid3D",
]

DEFAULT_MAX_CONDITION = 1e8
"""Largest condition number of ``J`` accepted before a transformation counts as singular."""


class AbstractTransform(ABC):
    """A smooth map ``P X = F(I X, zeta, t)`` with an invertible Jacobian ``J = dF/d(I X)``.

    Contract:

    1. ``dim`` (``n``) and ``zeta_size`` (``m``) give the sizes; ``zeta_names`` names the
       entries of ``zeta`` (they match the target kinematics that produce it).
    2. ``forward(x, zeta, t)`` maps points ``(..., n)`` of ``{I}`` to ``{P}``;
       ``inverse(xp, zeta, t)`` maps back.
    3. ``jacobian(x, zeta, t)`` is ``dF/d(I X)``, shape ``(..., n, n)``.
    4. ``feedforward(x, zeta, zetadot, t)`` is ``dF/dzeta zetadot + dF/dt``, shape ``(..., n)``.

    :meth:`to_inertial` combines them into ``J^-1 (v_P - feedforward)``, checking the
    condition number of ``J`` (subclasses with an orthogonal ``J`` skip the check).
    """

    dim: int
    zeta_size: int
    zeta_names: tuple[str, ...]
    max_condition: float = DEFAULT_MAX_CONDITION

    @abstractmethod
    def forward(self, x: ArrayLike, zeta: ArrayLike, t: float = 0.0) -> NDArray[np.float64]:
        """``P X = F(I X, zeta, t)``."""

    @abstractmethod
    def inverse(self, xp: ArrayLike, zeta: ArrayLike, t: float = 0.0) -> NDArray[np.float64]:
        """``I X = F^-1(P X, zeta, t)``."""

    @abstractmethod
    def jacobian(self, x: ArrayLike, zeta: ArrayLike, t: float = 0.0) -> NDArray[np.float64]:
        """``J = dF/d(I X)``, shape ``(..., n, n)``."""

    @abstractmethod
    def feedforward(
        self, x: ArrayLike, zeta: ArrayLike, zetadot: ArrayLike, t: float = 0.0
    ) -> NDArray[np.float64]:
        """``dF/dzeta zetadot + dF/dt``: how fast ``P X`` changes for a robot at rest."""

    def forward_series(
        self, x: ArrayLike, zetas: ArrayLike, ts: ArrayLike
    ) -> NDArray[np.float64]:
        """:meth:`forward` at every time of a run: ``x (n_t, ..., n)``, ``zetas (n_t, size)``.

        Rigid frames compute all the times at once; others loop over them.
        """
        x = np.asarray(x, dtype=float)
        zetas = np.asarray(zetas, dtype=float)
        out = np.empty_like(x)
        for k, t in enumerate(np.asarray(ts, dtype=float)):
            out[k] = self.forward(x[k], zetas[k], float(t))
        return out

    def to_inertial(
        self,
        x: ArrayLike,
        zeta: ArrayLike,
        zetadot: ArrayLike,
        v_p: ArrayLike,
        t: float = 0.0,
    ) -> NDArray[np.float64]:
        """Inertial velocity ``J^-1 (v_P - feedforward)`` that gives ``P Xdot = v_P``.

        Raises
        ------
        SingularJacobianError
            When ``cond(J)`` exceeds ``max_condition`` at some point (the message names the
            index of the first such point and the time).
        """
        x = np.asarray(x, dtype=float)
        jac = self.jacobian(x, zeta, t)
        check_invertible(jac, t, self.max_condition)
        rhs = np.asarray(v_p, dtype=float) - self.feedforward(x, zeta, zetadot, t)
        return np.linalg.solve(jac, rhs[..., None])[..., 0]


def check_invertible(jac: NDArray[np.float64], t: float, max_condition: float) -> None:
    """Raise :class:`SingularJacobianError` where ``cond(J) > max_condition`` (or non-finite)."""
    flat = jac.reshape(-1, jac.shape[-2], jac.shape[-1])
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(flat)
    bad = ~(cond <= max_condition)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SingularJacobianError(
            f"the Jacobian of the transformation is singular at t = {t:.6g} s for point "
            f"{i + 1} (agent {i + 1} in a simulation): condition number {cond[i]:.3g} > "
            f"{max_condition:.3g}; the transformation must stay invertible"
        )


def _zeta(zeta: ArrayLike, size: int, name: str) -> NDArray[np.float64]:
    z = np.asarray(zeta, dtype=float)
    if z.shape != (size,):
        raise TransformError(f"{name} expects a state zeta of shape ({size},), got {z.shape}")
    return z


class Rigid2D(AbstractTransform):
    """Rigid planar frame: ``P X = C^T (I X - I X_d)``, ``C = rotation_2d(psi)``.

    ``zeta = (x_d, y_d, psi)``: the target's position in ``{I}`` and its heading (angle of the
    target's x axis from the inertial x axis, counter-clockwise, radians). ``J = C^T``, and
    with ``omega = psidot`` the feedforward is ``-C^T I Xdot_d - omega z x P X``, so that
    ``to_inertial`` gives ``I Xdot_d + C (omega z x P X) + C chi_x`` (the paper's law 5-2).

    Examples
    --------
    >>> fr = Rigid2D()
    >>> np.round(fr.forward([1.0, 1.0], [1.0, 0.0, np.pi / 2]), 12) + 0.0
    array([1., 0.])
    """

    dim = 2
    zeta_size = 3
    zeta_names = ("x_d", "y_d", "psi")

    def forward(self, x, zeta, t=0.0):
        z = _zeta(zeta, 3, "Rigid2D")
        d = np.asarray(x, dtype=float) - z[:2]
        c, s = np.cos(z[2]), np.sin(z[2])
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)

    def forward_series(self, x, zetas, ts):
        x = np.asarray(x, dtype=float)
        z = np.asarray(zetas, dtype=float)
        shape = (len(z),) + (1,) * (x.ndim - 2)
        d0 = x[..., 0] - z[:, 0].reshape(shape)
        d1 = x[..., 1] - z[:, 1].reshape(shape)
        c, s = np.cos(z[:, 2]).reshape(shape), np.sin(z[:, 2]).reshape(shape)
        return np.stack([c * d0 + s * d1, -s * d0 + c * d1], -1)

    def inverse(self, xp, zeta, t=0.0):
        z = _zeta(zeta, 3, "Rigid2D")
        return np.asarray(xp, dtype=float) @ rotation_2d(z[2]).T + z[:2]

    def jacobian(self, x, zeta, t=0.0):
        z = _zeta(zeta, 3, "Rigid2D")
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(rotation_2d(z[2]).T, x.shape[:-1] + (2, 2)).copy()

    def feedforward(self, x, zeta, zetadot, t=0.0):
        zd = _zeta(zetadot, 3, "Rigid2D")
        xp = self.forward(x, zeta, t)
        z = _zeta(zeta, 3, "Rigid2D")
        c, s = np.cos(z[2]), np.sin(z[2])
        vd_p = np.array([c * zd[0] + s * zd[1], -s * zd[0] + c * zd[1]])
        w = zd[2]
        return -vd_p - w * np.stack([-xp[..., 1], xp[..., 0]], -1)

    def to_inertial(self, x, zeta, zetadot, v_p, t=0.0):
        # J = C^T is orthogonal: J^-1 = C, no conditioning check needed.
        z = _zeta(zeta, 3, "Rigid2D")
        rhs = np.asarray(v_p, dtype=float) - self.feedforward(x, zeta, zetadot, t)
        c, s = np.cos(z[2]), np.sin(z[2])
        return np.stack([c * rhs[..., 0] - s * rhs[..., 1], s * rhs[..., 0] + c * rhs[..., 1]], -1)

    def __repr__(self) -> str:
        return "Rigid2D()"


class Rigid3D(AbstractTransform):
    """Rigid frame in space: ``P X = C^T (I X - I X_d)``, ``C = Rz(yaw) Ry(pitch) Rx(roll)``.

    ``zeta = (x_d, y_d, z_d, roll, pitch, yaw)`` (Z-Y-X Euler angles, see
    :mod:`coopgvf.model.rotations`). ``J = C^T``; the body rates ``omega`` are recovered from the
    Euler rates in ``zetadot``, and the feedforward is ``-C^T I Xdot_d - omega x P X``, using
    ``d(C^T)/dt = -[omega]x C^T``.

    Examples
    --------
    >>> fr = Rigid3D()
    >>> zeta = [0.0, 0.0, 1.0, 0.0, 0.0, np.pi / 2]
    >>> np.round(fr.forward([0.0, 1.0, 1.0], zeta), 12) + 0.0
    array([1., 0., 0.])
    """

    dim = 3
    zeta_size = 6
    zeta_names = ("x_d", "y_d", "z_d", "roll", "pitch", "yaw")

    def rotation(self, zeta: ArrayLike) -> NDArray[np.float64]:
        """Body-to-inertial matrix ``C`` of the state ``zeta``."""
        z = _zeta(zeta, 6, "Rigid3D")
        return body_to_inertial_zyx(z[3:])

    def forward(self, x, zeta, t=0.0):
        z = _zeta(zeta, 6, "Rigid3D")
        return (np.asarray(x, dtype=float) - z[:3]) @ self.rotation(z)

    def forward_series(self, x, zetas, ts):
        x = np.asarray(x, dtype=float)
        z = np.asarray(zetas, dtype=float)
        c = body_to_inertial_zyx(z[:, 3:])  # (n_t, 3, 3)
        d = x - z[:, :3].reshape((len(z),) + (1,) * (x.ndim - 2) + (3,))
        flat = d.reshape(len(z), -1, 3)
        return np.matmul(flat, c).reshape(x.shape)

    def inverse(self, xp, zeta, t=0.0):
        z = _zeta(zeta, 6, "Rigid3D")
        return np.asarray(xp, dtype=float) @ self.rotation(z).T + z[:3]

    def jacobian(self, x, zeta, t=0.0):
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(self.rotation(zeta).T, x.shape[:-1] + (3, 3)).copy()

    def body_rates(self, zeta: ArrayLike, zetadot: ArrayLike) -> NDArray[np.float64]:
        """Angular velocity of ``{P}`` expressed in ``{P}`` from the Euler rates in zetadot."""
        z = _zeta(zeta, 6, "Rigid3D")
        zd = _zeta(zetadot, 6, "Rigid3D")
        return body_rates_from_euler_rates(z[3:], zd[3:])

    def feedforward(self, x, zeta, zetadot, t=0.0):
        zd = _zeta(zetadot, 6, "Rigid3D")
        c = self.rotation(zeta)
        xp = self.forward(x, zeta, t)
        w = self.body_rates(zeta, zetadot)
        return -(zd[:3] @ c) - np.cross(w, xp)

    def to_inertial(self, x, zeta, zetadot, v_p, t=0.0):
        rhs = np.asarray(v_p, dtype=float) - self.feedforward(x, zeta, zetadot, t)
        return rhs @ self.rotation(zeta).T

    def __repr__(self) -> str:
        return "Rigid3D()"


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


class ExpressionTransform(CallableTransform):
    """A transformation given by formulas, with an exact symbolic Jacobian and feedforward.

    The formulas may use the inertial coordinates ``x``, ``y`` (and ``z`` in 3-D), the time
    ``t`` and the names of the target's state (``zeta_names``, e.g. ``x_d, y_d, psi`` of a
    unicycle target). ``J``, ``dF/dzeta`` and ``dF/dt`` are differentiated by sympy.

    Examples
    --------
    A rigid motion combined with a time-varying scale ``s(t) = 1 + 0.2 sin(t)``:

    >>> tf = ExpressionTransform(
    ...     ["((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / (1 + 0.2*sin(t))",
    ...      "(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / (1 + 0.2*sin(t))"],
    ...     zeta_names=["x_d", "y_d", "psi"])
    >>> np.round(tf.forward([1.0, 0.0], [0.0, 0.0, 0.0], 0.0), 12)
    array([1., 0.])
    """

    def __init__(
        self,
        components: Sequence[str],
        zeta_names: Sequence[str] = (),
        *,
        max_condition: float = DEFAULT_MAX_CONDITION,
    ):
        dim = len(components)
        if dim not in (2, 3):
            raise TransformError(f"an expression transformation needs 2 or 3 formulas, got {dim}")
        coords = ("x", "y", "z")[:dim]
        zeta_names = tuple(zeta_names)
        clash = set(zeta_names) & (set(coords) | {"t"})
        if clash:
            raise TransformError(f"state names {sorted(clash)} clash with coordinates or t")
        variables = (*coords, *zeta_names, "t")
        self.components = tuple(Formula(c, variables) for c in components)
        self.texts = tuple(f.text for f in self.components)
        syms = self.components[0].symbols
        xs, zs, ts = syms[:dim], syms[dim : dim + len(zeta_names)], syms[-1]
        exprs = [f.expr for f in self.components]

        import sympy  # the Jacobian and the feed-forward terms are symbolic derivatives

        def compile_(e):
            return Formula.from_expr(sympy.simplify(e), variables)

        self._fwd = self.components
        self._j = [[compile_(sympy.diff(e, v)) for v in xs] for e in exprs]
        self._dz = [[compile_(sympy.diff(e, v)) for v in zs] for e in exprs]
        self._dtf = [compile_(sympy.diff(e, ts)) for e in exprs]
        super().__init__(
            self._eval_forward,
            dim,
            zeta_names,
            jacobian=self._eval_jacobian,
            dzeta=self._eval_dzeta if zeta_names else None,
            dt=self._eval_dt,
            max_condition=max_condition,
        )

    def _args(self, x, zeta, t):
        x = np.asarray(x, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        return [x[..., k] for k in range(self.dim)] + list(zeta) + [t], x.shape[:-1]

    @staticmethod
    def _table(formulas, args, shape):
        return np.array(
            [[np.broadcast_to(f(*args), shape) for f in row] for row in formulas], dtype=float
        )

    def _eval_forward(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table([self._fwd], args, shape)[0], 0, -1)

    def _eval_jacobian(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table(self._j, args, shape), (0, 1), (-2, -1))

    def _eval_dzeta(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table(self._dz, args, shape), (0, 1), (-2, -1))

    def _eval_dt(self, x, zeta, t):
        args, shape = self._args(x, zeta, t)
        return np.moveaxis(self._table([self._dtf], args, shape)[0], 0, -1)

    def __repr__(self) -> str:
        return f"ExpressionTransform({list(self.texts)!r}, zeta_names={list(self.zeta_names)!r})"
