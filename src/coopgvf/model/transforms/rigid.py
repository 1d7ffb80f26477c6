"""Rigid frames of a target: :class:`Rigid2D` (position and heading) and :class:`Rigid3D`
(position and Z-Y-X attitude), in closed form."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import TransformError
from coopgvf.model.rotations import body_rates_from_euler_rates, body_to_inertial_zyx, rotation_2d
from coopgvf.model.transforms.base import AbstractTransform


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
