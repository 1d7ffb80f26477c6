"""Rotation helpers: Z-Y-X Euler angles, skew matrices and Euler-rate kinematics.

Convention, in words: the attitude ``(roll, pitch, yaw)`` of a body (the target's frame
``{P}``) rotates the inertial frame ``{I}`` into the body by yaw about z, then pitch about the
new y, then roll about the new x (aerospace Z-Y-X, intrinsic). The body-to-inertial matrix is
``C = Rz(yaw) Ry(pitch) Rx(roll)``: a vector with components ``v_P`` in the body has
components ``C v_P`` in ``{I}``. Angular velocities ``(p, q, r)`` are body rates, expressed in
``{P}``. Angles in radians.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import AttitudeSingularityError

__all__ = [
    "PITCH_MARGIN",
    "body_rates_from_euler_rates",
    "body_to_inertial_zyx",
    "euler_rates_zyx",
    "rotation_2d",
    "skew",
]

PITCH_MARGIN = 1e-3
"""Distance in radians from pitch = +-pi/2 at which the Euler-rate equations are refused."""


def body_to_inertial_zyx(attitude: ArrayLike) -> NDArray[np.float64]:
    """Matrix ``C = Rz(yaw) Ry(pitch) Rx(roll)`` from ``attitude = (roll, pitch, yaw)``.

    Accepts shape ``(3,)`` or ``(..., 3)``; returns ``(3, 3)`` or ``(..., 3, 3)``.

    Examples
    --------
    >>> C = body_to_inertial_zyx([0.0, 0.0, np.pi / 2])
    >>> np.round(C @ [1.0, 0.0, 0.0], 12)  # body x axis points to inertial y
    array([0., 1., 0.])
    """
    att = np.asarray(attitude, dtype=float)
    flat = att.reshape(-1, 3)
    # intrinsic "ZYX" takes the angles in the order of the axes: yaw, pitch, roll
    from scipy.spatial.transform import Rotation  # here: only 3-D frames need it

    mats = Rotation.from_euler("ZYX", flat[:, ::-1]).as_matrix()
    return mats.reshape(att.shape[:-1] + (3, 3))


def rotation_2d(heading: ArrayLike) -> NDArray[np.float64]:
    """Planar rotation ``[[cos, -sin], [sin, cos]]`` from ``{P}`` to ``{I}``.

    Examples
    --------
    >>> np.round(rotation_2d(np.pi / 2) @ [1.0, 0.0], 12)
    array([0., 1.])
    """
    psi = np.asarray(heading, dtype=float)
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def skew(w: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix ``[w]x`` with ``[w]x v = w x v``.

    Examples
    --------
    >>> skew([0.0, 0.0, 1.0]) @ [1.0, 0.0, 0.0]
    array([0., 1., 0.])
    """
    w = np.asarray(w, dtype=float)
    z = np.zeros_like(w[..., 0])
    x, y, zz = w[..., 0], w[..., 1], w[..., 2]
    return np.stack(
        [np.stack([z, -zz, y], -1), np.stack([zz, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def _check_pitch(pitch: float) -> None:
    # Z-Y-X pitch lives in [-pi/2, pi/2]: beyond it (after wrapping) the attitude has passed
    # through the singularity between two samples, which a step of an ODE solver can do.
    wrapped = np.arctan2(np.sin(pitch), np.cos(pitch))
    if abs(wrapped) > np.pi / 2 - PITCH_MARGIN:
        raise AttitudeSingularityError(
            f"pitch = {pitch:.6g} rad is within {PITCH_MARGIN} rad of +-pi/2, where Z-Y-X Euler "
            "angles are singular (gimbal lock); keep |pitch| < pi/2 or reduce the body rates"
        )


def euler_rates_zyx(attitude: ArrayLike, body_rates: ArrayLike) -> NDArray[np.float64]:
    """Euler-angle rates ``(rolldot, pitchdot, yawdot)`` from body rates ``(p, q, r)``.

    The standard Z-Y-X kinematics (docs/theory.md section 7, item 4)::

        rolldot  = p + (q sin(roll) + r cos(roll)) tan(pitch)
        pitchdot = q cos(roll) - r sin(roll)
        yawdot   = (q sin(roll) + r cos(roll)) / cos(pitch)

    Raises
    ------
    AttitudeSingularityError
        When the pitch is within :data:`PITCH_MARGIN` of ``+-pi/2``.

    Examples
    --------
    >>> euler_rates_zyx([0.0, 0.0, 0.0], [0.0, 0.0, 0.5])
    array([0. , 0. , 0.5])
    """
    roll, pitch, _ = np.asarray(attitude, dtype=float)
    p, q, r = np.asarray(body_rates, dtype=float)
    _check_pitch(pitch)
    sr, cr = np.sin(roll), np.cos(roll)
    a = q * sr + r * cr
    return np.array([p + a * np.tan(pitch), q * cr - r * sr, a / np.cos(pitch)])


def body_rates_from_euler_rates(attitude: ArrayLike, euler_rates: ArrayLike) -> NDArray[np.float64]:
    """Body rates ``(p, q, r)`` from Z-Y-X Euler rates (the inverse of :func:`euler_rates_zyx`).

    Shapes ``(3,)`` or ``(..., 3)`` (broadcast together).

    ``p = rolldot - yawdot sin(pitch)``, ``q = pitchdot cos(roll) + yawdot sin(roll) cos(pitch)``,
    ``r = -pitchdot sin(roll) + yawdot cos(roll) cos(pitch)``. Defined at every attitude.

    Examples
    --------
    >>> att = [0.1, 0.2, 0.3]
    >>> w = [0.01, -0.02, 0.03]
    >>> bool(np.allclose(body_rates_from_euler_rates(att, euler_rates_zyx(att, w)), w))
    True
    """
    att = np.asarray(attitude, dtype=float)
    rates = np.asarray(euler_rates, dtype=float)
    roll, pitch = att[..., 0], att[..., 1]
    dr, dp, dy = rates[..., 0], rates[..., 1], rates[..., 2]
    sr, cr, sp, cp = np.sin(roll), np.cos(roll), np.sin(pitch), np.cos(pitch)
    return np.stack([dr - dy * sp, dp * cr + dy * sr * cp, -dp * sr + dy * cr * cp], axis=-1)
