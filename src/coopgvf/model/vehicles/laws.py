"""The vehicle laws: the inertial field's derivatives and every agent's command.

:func:`field_jacobians` (``du/dX``, ``du/dtheta``), :func:`field_time_derivative` (``du/dt``),
:func:`heading_correction` and :func:`vehicle_laws`, vectorised over agents; the compiled core
(``_core.h``: ``cg_field_jacobians``, ``cg_vehicle_law``) computes the same for one agent.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.model.field import GuidingField, inertial_command
from coopgvf.model.rotations import rotation_2d, skew
from coopgvf.model.transforms import AbstractTransform, Rigid2D, Rigid3D
from coopgvf.model.vehicles.models import VehicleParams

__all__ = [
    "SPEED_EPS",
    "TIME_STEP",
    "field_jacobians",
    "field_time_derivative",
    "heading_correction",
    "vehicle_laws",
]

#: Step of the central difference in time of the inertial field, s.
TIME_STEP = 1e-5
#: Speeds below this (m/s) count as zero where a direction is divided by a speed.
SPEED_EPS = 1e-9


def field_jacobians(
    field: GuidingField,
    transform: AbstractTransform,
    x: ArrayLike,
    theta: ArrayLike,
    zeta: ArrayLike,
    zetadot: ArrayLike,
    t: float = 0.0,
):
    """The inertial field ``u`` and its exact derivatives in ``I X`` and ``theta``.

    With ``u = J^-1 (chi_x(P X, theta) - feedforward)``. For a rigid frame (``J = C^T``,
    ``feedforward = -C^T I Xdot_d - omega x P X``)::

        du/dX     = C (dchi_x/dP X + [omega]x) C^T
        du/dtheta = C dchi_x/dtheta

    with ``dchi_x/d(P X, theta)`` from :meth:`GuidingField.jacobian`. Any other
    transformation: ``du/dtheta = J^-1 dchi_x/dtheta`` and ``du/dX`` by central differences.

    Returns
    -------
    u : ndarray, shape (..., n)
    chi_theta : ndarray, shape (...)
        The theta component of the field (without coordination).
    dudx : ndarray, shape (..., n, n)
    dudtheta : ndarray, shape (..., n)

    Examples
    --------
    >>> from coopgvf.model.paths import Circle
    >>> u, w, dudx, dudth = field_jacobians(GuidingField(Circle(1.0)), Rigid2D(),
    ...                                     [[1.0, 0.0]], [0.0], [0.0, 0.0, 0.0], [0, 0, 0])
    >>> np.round(dudx[0], 12) + 0.0, np.round(dudth[0], 12) + 0.0
    (array([[-1.,  0.],
           [ 0., -1.]]), array([-1.,  1.]))
    """
    x = np.asarray(x, dtype=float)
    theta = np.asarray(theta, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    zetadot = np.asarray(zetadot, dtype=float)
    n = field.dim
    x_p = transform.forward(x, zeta, t)
    chi_x, chi_theta = field.components(x_p, theta)
    u = transform.to_inertial(x, zeta, zetadot, chi_x, t)
    jac = field.jacobian(x_p, theta)
    a, b = jac[..., :n, :n], jac[..., :n, n]
    if isinstance(transform, Rigid2D | Rigid3D):
        if isinstance(transform, Rigid2D):
            c = rotation_2d(zeta[2])
            w = float(zetadot[2])
            rot = np.array([[0.0, -w], [w, 0.0]])
        else:
            c = transform.rotation(zeta)
            rot = skew(transform.body_rates(zeta, zetadot))
        dudx = np.einsum("ij,...jk,lk->...il", c, a + rot, c)
        dudtheta = np.einsum("ij,...j->...i", c, b)
        return u, chi_theta, dudx, dudtheta
    jt = transform.jacobian(x, zeta, t)
    dudtheta = np.linalg.solve(jt, b[..., None])[..., 0]
    h = 1e-6 * np.maximum(1.0, np.abs(x))
    cols = []
    for k in range(n):
        e = np.zeros(n)
        e[k] = 1.0
        hk = h[..., k : k + 1]
        up = inertial_command(field, transform, x + hk * e, theta, zeta, zetadot, t)[0]
        um = inertial_command(field, transform, x - hk * e, theta, zeta, zetadot, t)[0]
        cols.append((up - um) / (2 * hk))
    return u, chi_theta, np.stack(cols, axis=-1), dudtheta


def field_time_derivative(
    field: GuidingField,
    transform: AbstractTransform,
    rate: Callable[[float, NDArray[np.float64]], NDArray[np.float64]] | None,
    x: ArrayLike,
    theta: ArrayLike,
    zeta: ArrayLike,
    zetadot: ArrayLike,
    t: float = 0.0,
    *,
    zetaddot: ArrayLike | None = None,
    h: float = TIME_STEP,
) -> NDArray[np.float64]:
    """``du/dt`` at fixed ``I X`` and ``theta``: what the moving frame alone changes in ``u``.

    A central difference along the target's motion::

        zeta(t +- h)    ~ zeta +- h zetadot            (+ h^2/2 zetaddot when given)
        zetadot(t +- h) = rate(t +- h, zeta(t +- h))   (or zetadot +- h zetaddot)
        du/dt           ~ (u(t + h) - u(t - h)) / 2h

    second-order accurate: the ``h^2`` terms left out of ``zeta(t +- h)`` are the same on
    both sides and cancel.

    Parameters
    ----------
    rate : callable or None
        ``rate(t, zeta) -> zetadot``, the target's kinematics
        (:meth:`coopgvf.model.targets.AbstractKinematics.derivative`); not used when
        ``zetaddot`` is given.
    zetaddot : array_like, optional
        The target's second derivative, e.g. measured on board.

    Examples
    --------
    A circle on a frame turning at 1 rad/s about the origin:

    >>> from coopgvf.model.paths import Circle
    >>> from coopgvf.model.targets import Prescribed
    >>> tgt = Prescribed(["0", "0", "t"])
    >>> dudt = field_time_derivative(GuidingField(Circle(1.0)), Rigid2D(), tgt.derivative,
    ...                              [[1.0, 0.0]], [0.0], tgt.state(0.0), [0.0, 0.0, 1.0])
    >>> np.round(dudt, 6) + 0.0
    array([[-1.,  1.]])
    """
    x = np.asarray(x, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    zetadot = np.asarray(zetadot, dtype=float)
    zp, zm = zeta + h * zetadot, zeta - h * zetadot
    if zetaddot is not None:
        zdd = np.asarray(zetaddot, dtype=float)
        zp = zp + (0.5 * h * h) * zdd
        zm = zm + (0.5 * h * h) * zdd
        zdp, zdm = zetadot + h * zdd, zetadot - h * zdd
    else:
        zdp = np.asarray(rate(t + h, zp), dtype=float)
        zdm = np.asarray(rate(t - h, zm), dtype=float)
    up = inertial_command(field, transform, x, theta, zp, zdp, t + h)[0]
    um = inertial_command(field, transform, x, theta, zm, zdm, t - h)[0]
    return (up - um) / (2 * h)


def heading_correction(error: ArrayLike) -> NDArray[np.float64]:
    """``h(e)``: ``sin e`` where ``cos e >= 0``, else ``sign(sin e)`` (``+1`` at ``e = pi``).

    Examples
    --------
    >>> heading_correction([0.5, 2.0, np.pi, -2.0]).round(6)
    array([ 0.479426,  1.      ,  1.      , -1.      ])
    """
    e = np.asarray(error, dtype=float)
    s, c = np.sin(e), np.cos(e)
    return np.where(c >= 0, s, np.where(s >= 0, 1.0, -1.0))


def vehicle_laws(
    params: VehicleParams, u, chi_theta, coupling, dudx, dudtheta, dudt, psi
) -> dict[str, Any]:
    """Every agent's command from the inertial field and its derivatives (vectorised).

    Parameters
    ----------
    u, chi_theta, dudx, dudtheta, dudt :
        As from :func:`field_jacobians` and :func:`field_time_derivative`.
    coupling : ndarray, shape (N,)
        ``k_c c_i``, the consensus part of ``thetadot``.
    psi : ndarray, shape (N,)
        Headings (any value for integrators).

    Returns
    -------
    dict of ndarray
        ``xdot (N, n)``, ``thetadot``, ``omega`` (the turn rate command), ``speed``
        (commanded speed: ``|xdot|`` for integrators, ``v`` or ``V`` else), ``roll`` and
        ``climb`` (NaN except for fixed-wing), ``psi_d``, ``psid_dot``, ``field_speed``
        ``|u|``.
    """
    n = u.shape[-1]
    norm = np.sqrt(np.sum(u * u, axis=-1))
    safe = np.maximum(norm, SPEED_EPS)
    p = params
    steered, const, fw = p.steered, p.const, p.fixed_wing
    # speed: integrators keep the direction and scale, vehicles saturate
    scale = np.minimum(1.0, p.v_hi / safe)
    v = np.where(const, p.v_const, np.clip(norm, p.v_lo, p.v_hi))
    thetadot = np.where(steered & const, chi_theta * p.v_const / safe, chi_theta)
    thetadot = thetadot + coupling
    xdot = u * scale[:, None]
    psi = np.where(steered, psi, np.arctan2(u[:, 1], u[:, 0]))
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    climb = np.full(len(norm), np.nan)
    if n == 2:
        vh = v
    else:
        cmax = np.minimum(p.climb, v)
        climb = np.where(fw, np.clip(u[:, 2], -cmax, cmax), np.nan)
        vh = np.sqrt(np.maximum(v * v - np.where(fw, climb, 0.0) ** 2, 0.0))
        xdot[:, 2] = np.where(steered, np.where(fw, climb, 0.0), xdot[:, 2])
    xdot[:, 0] = np.where(steered, vh * cos_p, xdot[:, 0])
    xdot[:, 1] = np.where(steered, vh * sin_p, xdot[:, 1])
    udot = np.einsum("...ij,...j->...i", dudx, xdot) + dudtheta * thetadot[:, None] + dudt
    uh2 = u[:, 0] ** 2 + u[:, 1] ** 2
    psi_d = np.arctan2(u[:, 1], u[:, 0])
    psid_dot = (u[:, 0] * udot[:, 1] - u[:, 1] * udot[:, 0]) / (uh2 + SPEED_EPS**2)
    w_lim = p.w_max
    with np.errstate(invalid="ignore", divide="ignore"):
        w_lim = np.where(fw, np.minimum(w_lim, p.g0 * np.tan(p.bank) / v), w_lim)
    omega = np.clip(psid_dot + p.k_psi * heading_correction(psi_d - psi), -w_lim, w_lim)
    omega = np.where(steered, omega, np.nan)
    roll = np.where(fw, np.arctan(v * np.where(fw, omega, 0.0) / p.g0), np.nan)
    speed = np.where(steered, v, np.sqrt(np.sum(xdot * xdot, axis=-1)))
    return {"xdot": xdot, "thetadot": thetadot, "omega": omega, "speed": speed,
            "roll": roll, "climb": climb, "psi_d": psi_d, "psid_dot": psid_dot,
            "field_speed": norm, "udot": udot, "psi": psi}
