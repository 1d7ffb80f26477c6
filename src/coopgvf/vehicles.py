"""Vehicle models: agents that cannot move in every direction (math.md section 9).

The paper's agents are single integrators, ``I Xdot = u``, with ``u`` the inertial field of
:func:`coopgvf.field.inertial_command`. Real vehicles have a heading, a speed range and a turn
limit. Each agent of a :class:`VehicleSystem` has one of three models:

- :class:`IntegratorModel`: ``I Xdot = u``, optionally with the speed saturated to ``v_max``
  (the direction kept);
- :class:`UnicycleModel` (rover, boat; 2-D): ``xdot = v cos psi, ydot = v sin psi,
  psidot = omega``, the speed ``v`` commanded within ``[v_min, v_max]`` (or constant) and the
  turn rate ``|omega| <= turn_rate_max``;
- :class:`FixedWingModel` (3-D): airspeed ``V`` within ``[v_min, v_max]`` (or constant),
  course ``psi`` in the horizontal plane, climb rate ``hdot`` limited, and the roll angle of
  the coordinated turn ``phi = atan(V omega / g0)`` limited by the bank limit (which bounds
  ``omega`` by ``g0 tan(bank_max) / V``).

The heading law of both (math.md section 9)::

    psi_d     = atan2(u_y, u_x)
    psidot_d  = (u_x udot_y - u_y udot_x) / (u_x^2 + u_y^2)
    udot      = du/dX Xdot + du/dtheta thetadot + du/dt
    omega     = sat(psidot_d + k_psi h(psi_d - psi), turn limit)

with ``h(e) = sin e`` where ``cos e >= 0`` and ``sign(sin e)`` (``+1`` at ``e = pi``) beyond a
quarter turn: the sine law for small errors, at full strength beyond 90 degrees so that a
vehicle facing away from the field does not rest on the antipodal equilibrium of the pure
sine law. ``du/dX`` and ``du/dtheta`` are exact (:func:`field_jacobians`, from
:meth:`coopgvf.field.GuidingField.jacobian` and the closed-form frame of a rigid target);
``du/dt``, the moving frame's own contribution, is a central difference in time along the
target's motion (:func:`field_time_derivative`).

Feasibility (:meth:`VehicleSystem.demand`): at every stored sample, the command each agent
would need once converged, at its current ``theta`` (the point ``f(theta)`` of the path, moving
with the ideal ``thetadot = s``), is compared with its limits. A demand beyond a limit for
longer than the model's ``grace`` period (1 s by default) makes the run infeasible: a
:class:`UserWarning` names the first agent, time and reason, and ``result.attrs`` holds
``feasible`` and ``infeasible_first`` (written to ``summary.json``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.field import GuidingField, inertial_command
from coopgvf.kinematics import Static
from coopgvf.rotations import rotation_2d, skew
from coopgvf.simulation import CooperativeSystem
from coopgvf.transforms import AbstractTransform, Rigid2D, Rigid3D

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.result import SimulationResult

__all__ = [
    "GRAVITY",
    "MODELS",
    "TIME_STEP",
    "FixedWingModel",
    "IntegratorModel",
    "UnicycleModel",
    "VehicleModel",
    "VehicleParams",
    "VehicleSystem",
    "describe_infeasibility",
    "field_jacobians",
    "field_time_derivative",
    "heading_correction",
    "plot_vehicle_result",
    "vehicle_laws",
]

#: Standard gravity, m/s^2 (coordinated turn of a fixed-wing aircraft).
GRAVITY = 9.80665
#: Step of the central difference in time of the inertial field, s.
TIME_STEP = 1e-5
#: Speeds below this (m/s) count as zero where a direction is divided by a speed.
SPEED_EPS = 1e-9
#: Relative margin before a demand counts as beyond a limit.
LIMIT_MARGIN = 1e-6

_INTEGRATOR, _UNICYCLE, _FIXED_WING = 0, 1, 2


# ----------------------------------------------------------------------------- the models


def _limit(value: float | None, name: str, *, allow_zero: bool = False) -> float:
    """A limit as a float (``inf`` for none), refusing non-positive or non-finite values."""
    if value is None:
        return math.inf
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise CoopGVFError(f"{name} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True, kw_only=True)
class VehicleModel:
    """Base of the agent models: the parameters and limits of one vehicle.

    Parameters
    ----------
    grace : float
        Seconds a demand may stay beyond a limit before the run is flagged infeasible.
    """

    kind: ClassVar[str] = ""
    code: ClassVar[int] = -1
    dims: ClassVar[tuple[int, ...]] = (2, 3)
    has_heading: ClassVar[bool] = False
    grace: float = 1.0

    def __post_init__(self) -> None:
        g = float(self.grace)
        if not math.isfinite(g) or g < 0:
            raise CoopGVFError(f"grace must be a finite number of seconds >= 0, got {self.grace!r}")

    def check_dim(self, dim: int) -> None:
        """Refuse a model used in a dimension it does not exist in."""
        if dim not in self.dims:
            raise CoopGVFError(
                f"model {self.kind!r} is {self.dims[0]}-D only, but the problem is {dim}-D"
            )

    # per-agent parameter row: v_lo, v_hi, v_const, w_max, k_psi, bank, climb, gravity
    def row(self) -> tuple[float, ...]:
        raise NotImplementedError  # pragma: no cover


@dataclass(frozen=True, kw_only=True)
class IntegratorModel(VehicleModel):
    """The paper's agent, ``I Xdot = u``, with an optional speed limit.

    Parameters
    ----------
    v_max : float, optional
        Largest speed, m/s: beyond it the command keeps its direction and is scaled down.

    Examples
    --------
    >>> IntegratorModel(v_max=2.0).kind
    'integrator'
    """

    kind: ClassVar[str] = "integrator"
    code: ClassVar[int] = _INTEGRATOR
    v_max: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        _limit(self.v_max, "v_max")

    @property
    def plain(self) -> bool:
        """True for the paper's unlimited integrator."""
        return self.v_max is None

    def row(self):
        return (0.0, _limit(self.v_max, "v_max"), math.nan, math.inf, 0.0, math.nan, math.nan,
                GRAVITY)


def _speeds(model, *, need_min_positive: bool = False) -> tuple[float, float, float]:
    lo = float(model.v_min)
    if not math.isfinite(lo) or lo < 0:
        raise CoopGVFError(f"v_min must be a finite number >= 0, got {model.v_min!r}")
    if need_min_positive and not lo > 0:
        raise CoopGVFError(f"v_min must be > 0 for a fixed-wing aircraft, got {model.v_min!r}")
    hi = _limit(model.v_max, "v_max")
    if hi < lo:
        raise CoopGVFError(f"v_max = {hi:g} m/s is below v_min = {lo:g} m/s")
    const = math.nan
    if model.speed is not None:
        const = float(model.speed)
        if not math.isfinite(const) or const <= 0:
            raise CoopGVFError(f"speed must be a finite number > 0, got {model.speed!r}")
        if not lo <= const <= hi:
            raise CoopGVFError(
                f"the constant speed {const:g} m/s is outside [v_min, v_max] = [{lo:g}, {hi:g}]"
            )
    k = float(model.k_psi)
    if not math.isfinite(k) or k <= 0:
        raise CoopGVFError(f"k_psi must be a finite number > 0, got {model.k_psi!r}")
    return lo, hi, const


@dataclass(frozen=True, kw_only=True)
class UnicycleModel(VehicleModel):
    """A rover or a boat (2-D): position and heading, no sideways motion.

    Parameters
    ----------
    v_min, v_max : float
        Range of the commanded speed ``v = sat(|u|)``, m/s (``v_max`` unlimited when None).
    speed : float, optional
        A constant speed instead (m/s); ``thetadot`` is then scaled by ``v / |u|``.
    turn_rate_max : float, optional
        Largest ``|omega|``, rad/s (unlimited when None).
    k_psi : float
        Gain of the heading error, 1/s.

    Examples
    --------
    >>> UnicycleModel(v_max=4.0, turn_rate_max=8.0).has_heading
    True
    """

    kind: ClassVar[str] = "unicycle"
    code: ClassVar[int] = _UNICYCLE
    dims: ClassVar[tuple[int, ...]] = (2,)
    has_heading: ClassVar[bool] = True
    v_min: float = 0.0
    v_max: float | None = None
    speed: float | None = None
    turn_rate_max: float | None = None
    k_psi: float = 5.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _speeds(self)
        _limit(self.turn_rate_max, "turn_rate_max")

    def row(self):
        lo, hi, const = _speeds(self)
        return (lo, hi, const, _limit(self.turn_rate_max, "turn_rate_max"), float(self.k_psi),
                math.nan, math.nan, GRAVITY)


@dataclass(frozen=True, kw_only=True)
class FixedWingModel(VehicleModel):
    """A fixed-wing aircraft (3-D): airspeed, course, climb rate and coordinated turns.

    ``xdot = V_h cos psi, ydot = V_h sin psi, zdot = hdot``, ``V_h = sqrt(V^2 - hdot^2)``,
    ``psidot = omega``, with ``V = sat(|u|, v_min, v_max)``, ``hdot = sat(u_z, climb_rate_max)``
    and ``|omega| <= min(turn_rate_max, g0 tan(bank_max) / V)``; the roll output is
    ``phi = atan(V omega / g0)``, within ``bank_max`` by construction.

    Parameters
    ----------
    v_min, v_max : float
        Airspeed range, m/s (``0 < v_min <= v_max``); a small UAV flies at 12-25 m/s.
    speed : float, optional
        A constant airspeed instead (then no speed authority is left for the formation).
    bank_max : float
        Bank limit, rad (``0 < bank_max < pi/2``).
    climb_rate_max : float, optional
        Largest ``|hdot|``, m/s (at most the airspeed).
    turn_rate_max : float, optional
        An extra limit on ``|omega|``, rad/s.
    k_psi : float
        Gain of the course error, 1/s.
    gravity : float
        ``g0``, m/s^2.

    Examples
    --------
    >>> FixedWingModel(v_min=12.0, v_max=25.0, climb_rate_max=5.0).bank_max
    0.7853981633974483
    """

    kind: ClassVar[str] = "fixed-wing"
    code: ClassVar[int] = _FIXED_WING
    dims: ClassVar[tuple[int, ...]] = (3,)
    has_heading: ClassVar[bool] = True
    v_min: float = 12.0
    v_max: float | None = 25.0
    speed: float | None = None
    bank_max: float = math.pi / 4
    climb_rate_max: float | None = None
    turn_rate_max: float | None = None
    k_psi: float = 1.0
    gravity: float = GRAVITY

    def __post_init__(self) -> None:
        super().__post_init__()
        _speeds(self, need_min_positive=True)
        b = float(self.bank_max)
        if not 0 < b < math.pi / 2:
            raise CoopGVFError(f"bank_max must be in (0, pi/2) rad, got {self.bank_max!r}")
        _limit(self.climb_rate_max, "climb_rate_max")
        _limit(self.turn_rate_max, "turn_rate_max")
        g = float(self.gravity)
        if not math.isfinite(g) or g <= 0:
            raise CoopGVFError(f"gravity must be a finite number > 0, got {self.gravity!r}")

    def row(self):
        lo, hi, const = _speeds(self, need_min_positive=True)
        return (lo, hi, const, _limit(self.turn_rate_max, "turn_rate_max"), float(self.k_psi),
                float(self.bank_max), _limit(self.climb_rate_max, "climb_rate_max"),
                float(self.gravity))


#: The models by the name a scenario file uses (``[[agents]] model = "..."``).
MODELS: dict[str, type[VehicleModel]] = {
    IntegratorModel.kind: IntegratorModel,
    UnicycleModel.kind: UnicycleModel,
    FixedWingModel.kind: FixedWingModel,
}


# ----------------------------------------------------------------------------- field rates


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
    >>> from coopgvf.paths import Circle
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
        (:meth:`coopgvf.kinematics.AbstractKinematics.derivative`); not used when
        ``zetaddot`` is given.
    zetaddot : array_like, optional
        The target's second derivative, e.g. measured on board.

    Examples
    --------
    A circle on a frame turning at 1 rad/s about the origin:

    >>> from coopgvf.paths import Circle
    >>> from coopgvf.kinematics import Prescribed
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


class VehicleParams:
    """The parameters of a list of models as per-agent arrays, for the vectorised laws.

    Attributes ``v_lo, v_hi, v_const`` (NaN: commanded speed), ``w_max, k_psi, bank, climb,
    g0, grace`` (shape ``(N,)``, ``inf`` where unlimited) and the masks ``steered`` (has a
    heading), ``const`` (constant speed), ``fixed_wing``.

    Examples
    --------
    >>> p = VehicleParams([IntegratorModel(), UnicycleModel(v_max=4.0)])
    >>> p.v_hi.tolist(), p.steered.tolist()
    ([inf, 4.0], [False, True])
    """

    def __init__(self, models: Sequence[VehicleModel]):
        self.models = tuple(models)
        rows = np.array([m.row() for m in self.models], dtype=float).reshape(-1, 8)
        (self.v_lo, self.v_hi, self.v_const, self.w_max, self.k_psi, self.bank, self.climb,
         self.g0) = rows.T.copy()
        self.code = np.array([m.code for m in self.models], dtype=np.int64)
        self.grace = np.array([float(m.grace) for m in self.models])
        self.steered = np.array([m.has_heading for m in self.models], dtype=bool)
        self.const = ~np.isnan(self.v_const)
        self.fixed_wing = self.code == _FIXED_WING

    def take(self, index: Sequence[int]) -> VehicleParams:
        """The parameters of the agents ``index`` (0-based)."""
        return VehicleParams([self.models[i] for i in index])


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


# ----------------------------------------------------------------------------- the system


@dataclass
class VehicleSystem(CooperativeSystem):
    """A :class:`~coopgvf.simulation.CooperativeSystem` whose agents are vehicles.

    The state is ``y = (zeta, I X_1..I X_N, theta_1..theta_N, psi_a, psi_b, ...)``: the
    headings of the agents that have one (unicycles, fixed-wing aircraft), in agent order,
    after the thetas. :meth:`split` still returns ``(zeta, X, theta)``, so that
    :func:`coopgvf.simulation.simulate` and :func:`coopgvf.result.build_result` work
    unchanged; :meth:`headings_of` gives the headings.

    Parameters
    ----------
    vehicles : VehicleModel or sequence of VehicleModel
        One per agent (one model: the same for all); plain integrators by default.
    headings : array_like, shape (N,), optional
        Initial headings, rad (NaN or None: along the field's direction at ``t = 0``);
        ignored for integrators.

    Examples
    --------
    >>> from coopgvf import Circle, Static
    >>> sys_ = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
    ...                      positions=[[3.0, 0.0]], thetas=[0.0],
    ...                      vehicles=UnicycleModel(v_max=2.0, turn_rate_max=4.0),
    ...                      headings=[0.0])
    >>> sys_.state_size, sys_.rhs(0.0, sys_.initial_state()).shape
    (7, (7,))
    """

    vehicles: VehicleModel | Sequence[VehicleModel] | None = None
    headings: ArrayLike | None = None
    #: Steady wind, the air's velocity in ``{I}`` (m/s, 3-D): fixed-wing agents then fly the
    #: airspeed and heading that keep their course (:meth:`apply_wind`); None: calm air.
    wind: ArrayLike | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.wind is not None:
            w = np.asarray(self.wind, dtype=float).reshape(-1)
            if w.shape != (3,) or self.dim != 3 or not np.all(np.isfinite(w)):
                raise CoopGVFError(f"wind must be 3 finite numbers (m/s, a 3-D problem), got "
                                   f"{self.wind!r}")
            self.wind = w if np.any(w) else None
        N, n = self.n_agents, self.dim
        models = self.vehicles
        if models is None:
            models = IntegratorModel()
        if isinstance(models, VehicleModel):
            models = [models] * N
        models = tuple(models)
        if len(models) != N:
            raise CoopGVFError(f"vehicles must have {N} entries (one per agent), got {len(models)}")
        for i, m in enumerate(models):
            if not isinstance(m, VehicleModel):
                raise CoopGVFError(
                    f"vehicle of agent {i + 1} must be a VehicleModel, got {type(m).__name__}"
                )
            try:
                m.check_dim(n)
            except CoopGVFError as err:
                raise CoopGVFError(f"agent {i + 1}: {err}") from None
        self.vehicles = models
        self.params = VehicleParams(models)
        self._heading_index = np.flatnonzero(self.params.steered)
        # initial headings: given, or along the field at t = 0
        zeta0 = self.kinematics.initial_state()
        u0, _ = inertial_command(self.field, self.transform, self.positions, self.thetas, zeta0,
                                 self.kinematics.derivative(0.0, zeta0), 0.0)
        aligned = np.arctan2(u0[:, 1], u0[:, 0])
        if self.headings is None:
            psi0 = aligned
        else:
            psi0 = np.asarray(self.headings, dtype=float).reshape(-1)
            if psi0.shape != (N,):
                raise CoopGVFError(f"headings must have {N} entries, got {psi0.shape[0]}")
            if np.any(np.isinf(psi0)):
                raise CoopGVFError("headings must be finite (or NaN: along the field)")
            psi0 = np.where(np.isnan(psi0), aligned, psi0)
        self.headings = psi0

    # -- layout ---------------------------------------------------------------------------
    @property
    def state_size(self) -> int:
        return super().state_size + len(self._heading_index)

    def initial_state(self) -> NDArray[np.float64]:
        """``y(0) = (zeta0, I X, theta, headings of the steered agents)``."""
        return np.concatenate([super().initial_state(), self.headings[self._heading_index]])

    def split(self, y: NDArray[np.float64]):
        """``(zeta, X (..., N, n), theta (..., N))``, as for a plain system."""
        m, n, N = self.kinematics.state_size, self.dim, self.n_agents
        zeta = y[..., :m]
        x = y[..., m : m + N * n].reshape(y.shape[:-1] + (N, n))
        theta = y[..., m + N * n : m + N * (n + 1)]
        return zeta, x, theta

    def headings_of(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Headings ``(..., N)`` of a state (NaN for agents without one)."""
        start = self.kinematics.state_size + self.n_agents * (self.dim + 1)
        out = np.full(y.shape[:-1] + (self.n_agents,), np.nan)
        out[..., self._heading_index] = y[..., start:]
        return out

    def vehicle_rows(self) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """The agents' vehicle rows ``(N, 9)`` (the model's code, then
        :meth:`VehicleModel.row`: the layout of :class:`coopgvf.compiled.Vehicle`) and the
        wind (or None), for the compiled RK4 (:func:`coopgvf.kernels.is_vehicle_system`).

        Examples
        --------
        >>> from coopgvf import Circle, Static
        >>> sys_ = VehicleSystem(GuidingField(Circle(1.0)), Static([0.0, 0.0]),
        ...                      positions=[[3.0, 0.0]], thetas=[0.0],
        ...                      vehicles=UnicycleModel(v_max=2.0))
        >>> rows, wind = sys_.vehicle_rows()
        >>> rows[0, :3].tolist(), wind is None
        ([1.0, 0.0, 2.0], True)
        """
        rows = np.array([(m.code, *m.row()) for m in self.vehicles], dtype=float)
        return rows, self.wind

    # -- the laws -------------------------------------------------------------------------
    def _time_derivative(self, x, theta, zeta, zetadot, t):
        if isinstance(self.kinematics, Static) and isinstance(self.transform, Rigid2D | Rigid3D):
            return np.zeros_like(x)  # a frame at rest adds nothing
        return field_time_derivative(self.field, self.transform, self.kinematics.derivative,
                                     x, theta, zeta, zetadot, t)

    def laws(self, u, chi_theta, coupling, dudx, dudtheta, dudt, psi) -> dict[str, Any]:
        """Every agent's command (:func:`vehicle_laws` with this system's models)."""
        return vehicle_laws(self.params, u, chi_theta, coupling, dudx, dudtheta, dudt, psi)

    def commands(self, t: float, y: NDArray[np.float64],
                 coupling: NDArray[np.float64] | None = None) -> dict[str, Any]:
        """Every agent's command at state ``y`` (see :meth:`laws`), plus ``zetadot``.

        ``coupling`` (shape ``(N,)``) is ``k_c c_i``; by default the consensus of the
        formation over the true thetas (the communication engine gives its own, from the
        messages each agent holds).
        """
        zeta, x, theta = self.split(y)
        psi = self.headings_of(y)
        zetadot = self.kinematics.derivative(t, zeta)
        if coupling is None:
            coupling = np.zeros(self.n_agents)
            if self.formation is not None and self.k_c:
                coupling = self.k_c * self.formation.consensus(theta)
        u, chi_theta, dudx, dudth = field_jacobians(self.field, self.transform, x, theta, zeta,
                                                   zetadot, t)
        dudt = self._time_derivative(x, theta, zeta, zetadot, t)
        out = self.laws(u, chi_theta, coupling, dudx, dudth, dudt, psi)
        if self.wind is not None:
            self.apply_wind(out)
        out["zetadot"] = zetadot
        out["u"] = u
        return out

    def apply_wind(self, out: dict[str, Any]) -> None:
        """Fly the fixed-wing agents' commands in the steady wind ``w`` (in place).

        The law's horizontal velocity ``V_h e`` (``e`` along the course ``psi``) is taken as
        the ground velocity wanted; the aircraft flies the airspeed of the wind triangle,
        ``V_a = sat(sqrt(|V_h e - w_h|^2 + hdot^2), v_min, v_max)``, with the heading that
        keeps its course, so that its ground velocity (air velocity plus wind) is
        ``G e + (0, 0, hdot + w_z)``, ``G = w_h.e + sqrt(V_ah^2 - (w_h x e)^2)``: ``V_h``
        itself unless the airspeed saturates. ``out["airspeed"]`` gets ``V_a``, the roll
        ``atan(omega G / (g0 cos(psi - psi_a)))`` (the coordinated turn in wind).
        """
        p = self.params
        fw = p.fixed_wing
        w = np.asarray(self.wind, dtype=float)
        xdot, climb = out["xdot"], np.where(fw, out["climb"], 0.0)
        psi = out["psi"]
        e = np.stack([np.cos(psi), np.sin(psi)], axis=-1)
        vh = np.sqrt(np.maximum(np.where(fw, out["speed"], 0.0) ** 2 - climb**2, 0.0))
        air = vh[:, None] * e - w[:2]
        va = np.clip(np.sqrt(np.sum(air * air, axis=-1) + climb**2), p.v_lo, p.v_hi)
        vah = np.sqrt(np.maximum(va * va - climb * climb, 0.0))
        along = e @ w[:2]
        cross = e[:, 0] * w[1] - e[:, 1] * w[0]
        g = along + np.sqrt(np.maximum(vah * vah - cross * cross, 0.0))
        psi_a = np.arctan2(g * e[:, 1] - w[1], g * e[:, 0] - w[0])
        with np.errstate(invalid="ignore"):
            roll = np.arctan(np.where(fw, out["omega"], 0.0) * g / (
                p.g0 * np.maximum(np.cos(psi - psi_a), 0.5)))
        xdot[:, 0] = np.where(fw, g * e[:, 0], xdot[:, 0])
        xdot[:, 1] = np.where(fw, g * e[:, 1], xdot[:, 1])
        xdot[:, 2] = np.where(fw, climb + w[2], xdot[:, 2])
        out["roll"] = np.where(fw, np.clip(roll, -p.bank, p.bank), out["roll"])
        out["airspeed"] = np.where(fw, va, np.nan)

    def rhs(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dy/dt``: the target, every agent's motion, theta and the headings."""
        return self.state_rate(self.commands(t, y))

    def state_rate(self, commands: dict[str, Any]) -> NDArray[np.float64]:
        """``dy/dt`` from the :meth:`commands` at a state."""
        c = commands
        return np.concatenate([c["zetadot"], c["xdot"].ravel(), c["thetadot"],
                               c["omega"][self._heading_index]])

    # -- feasibility ----------------------------------------------------------------------
    def demand(self, t: float, y: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """What each agent would need once converged, at its current ``theta``.

        At the path point ``X* = F^-1(f(theta_i), zeta, t)`` moving with the ideal
        ``thetadot = s`` (no coordination): the speed ``|u*|`` (for a constant-speed vehicle,
        the least speed that keeps up with the path, ``min_{l >= 0} |a + l b|`` with ``a``
        the velocity of the point fixed in {P} and ``b = u* - a``), the turn rate
        ``psidot*`` of the field's direction along that motion (the motion of a
        constant-speed vehicle being scaled to its speed), the climb rate ``u*_z`` and the
        bank ``atan(V psidot* / g0)`` of the coordinated turn.

        Returns
        -------
        dict of ndarray, shape (N,)
            ``speed``, ``turn_rate``, ``climb_rate`` (NaN in 2-D), ``bank`` (NaN but for
            fixed-wing agents).
        """
        zeta, _, theta = self.split(y)
        zetadot = self.kinematics.derivative(t, zeta)
        tf, fld, p = self.transform, self.field, self.params
        x_star = tf.inverse(fld.path.evaluate(theta), zeta, t)
        u, _, dudx, dudth = field_jacobians(fld, tf, x_star, theta, zeta, zetadot, t)
        dudt = self._time_derivative(x_star, theta, zeta, zetadot, t)
        norm = np.sqrt(np.sum(u * u, axis=-1))
        safe = np.maximum(norm, SPEED_EPS)
        const = self.params.const
        scale = np.where(const, self.params.v_const / safe, 1.0)
        xdot = u * scale[:, None]
        thetadot = fld.sign * scale
        udot = np.einsum("...ij,...j->...i", dudx, xdot) + dudth * thetadot[:, None] + dudt
        uh2 = u[:, 0] ** 2 + u[:, 1] ** 2
        turn = (u[:, 0] * udot[:, 1] - u[:, 1] * udot[:, 0]) / (uh2 + SPEED_EPS**2)
        speed = norm
        if np.any(const):
            a = tf.to_inertial(x_star, zeta, zetadot, np.zeros_like(x_star), t)
            b = u - a
            lam = np.maximum(0.0, -np.sum(a * b, axis=-1) / np.maximum(np.sum(b * b, -1),
                                                                        SPEED_EPS**2))
            keep_up = np.sqrt(np.sum((a + lam[:, None] * b) ** 2, axis=-1))
            speed = np.where(const, keep_up, norm)
        v = np.where(const, p.v_const, np.clip(norm, p.v_lo, p.v_hi))
        climb = u[:, 2] if self.dim == 3 else np.full(len(norm), np.nan)
        bank = np.where(p.fixed_wing, np.arctan(v * np.abs(turn) / p.g0), np.nan)
        return {"speed": speed, "turn_rate": turn, "climb_rate": climb, "bank": bank}

    def _violations(self, t, dem) -> list[dict[str, Any]]:
        """Intervals where a demand exceeds a limit for longer than the grace period."""
        out = []
        p = self.params
        steered, const, fw = p.steered, p.const, p.fixed_wing
        commanded = ~const
        speed, turn = dem["speed"], np.abs(dem["turn_rate"])
        # (reason, value, limit, +1: above the limit / -1: below it, applies to, unit)
        checks = [
            ("speed above v_max", speed, p.v_hi, 1, commanded | ~steered, "m/s"),
            ("speed below v_min", speed, p.v_lo, -1, commanded & steered & (p.v_lo > 0), "m/s"),
            ("target faster than the constant speed", speed, p.v_const, 1, const & steered,
             "m/s"),
            ("turn rate above turn_rate_max", turn, p.w_max, 1, steered, "rad/s"),
        ]
        if self.dim == 3:
            checks += [
                ("bank above bank_max", dem["bank"], p.bank, 1, fw, "rad"),
                ("climb rate above climb_rate_max", np.abs(dem["climb_rate"]), p.climb, 1, fw,
                 "m/s"),
            ]
        for reason, value, limit, side, applies, unit in checks:
            limit = np.broadcast_to(limit, value.shape)
            excess = side * (value - limit)
            with np.errstate(invalid="ignore"):
                bad = (excess > LIMIT_MARGIN * np.abs(limit)) & applies[None, :]
                bad &= np.isfinite(value)
            for i in np.flatnonzero(bad.any(axis=0)):
                run = _first_long_run(t, bad[:, i], p.grace[i])
                if run is None:
                    continue
                k0, k1 = run
                worst = int(k0 + np.argmax(excess[k0 : k1 + 1, i]))
                out.append({
                    "t": float(t[k0]), "agent": int(i + 1), "reason": reason,
                    "value": float(value[worst, i]), "limit": float(limit[worst, i]),
                    "unit": unit, "duration": float(t[k1] - t[k0]), "t_worst": float(t[worst]),
                })
        out.sort(key=lambda d: (d["t"], d["agent"]))
        return out

    def finish_result(self, result: SimulationResult, y: NDArray[np.float64]) -> None:
        """Add the vehicles' time series and the feasibility report to ``result``.

        Called by :func:`coopgvf.result.build_result`. ``result.extra`` gains, per agent:
        ``heading``, ``speed``, ``speed_command``, ``turn_rate_command``, ``roll_command``,
        ``climb_rate_command``, ``field_speed`` and the demands (``demand_speed``,
        ``demand_turn_rate``, ``demand_climb_rate``, ``demand_bank``); ``result.attrs``
        gains ``vehicle_models``, ``feasible``, ``infeasible_first`` and ``infeasibilities``.
        A :class:`UserWarning` reports an infeasible run.
        """
        t = np.asarray(result.t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), self.state_size)
        names = ("heading", "speed", "speed_command", "turn_rate_command", "roll_command",
                 "climb_rate_command", "field_speed", "demand_speed", "demand_turn_rate",
                 "demand_climb_rate", "demand_bank")
        series = {k: np.full((len(t), self.n_agents), np.nan) for k in names}
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            for k in range(len(t)):
                if not np.all(np.isfinite(y[k])):
                    continue
                try:
                    c = self.commands(float(t[k]), y[k])
                    d = self.demand(float(t[k]), y[k])
                except CoopGVFError:
                    continue
                _store_commands(series, k, c)
                series["demand_speed"][k] = d["speed"]
                series["demand_turn_rate"][k] = d["turn_rate"]
                series["demand_climb_rate"][k] = d["climb_rate"]
                series["demand_bank"][k] = d["bank"]
        for name in names:
            result.extra[name] = (("time", "agent"), series[name], {"units": _UNITS[name]})
        dem = {"speed": series["demand_speed"], "turn_rate": series["demand_turn_rate"],
               "climb_rate": series["demand_climb_rate"], "bank": series["demand_bank"]}
        found = self._violations(t, dem)
        result.attrs["vehicle_models"] = ",".join(m.kind for m in self.vehicles)
        result.attrs["feasible"] = not found
        result.attrs["infeasible_first"] = found[0] if found else None
        result.attrs["infeasibilities"] = found
        if found:
            first = found[0]
            label = f"{result.name}: " if result.name else ""
            more = f" ({len(found) - 1} more in summary.json)" if len(found) > 1 else ""
            warnings.warn(
                f"{label}infeasible: agent {first['agent']} from t = {first['t']:.3g} s: "
                f"{first['reason']} (needs {first['value']:.3g} {first['unit']}, limit "
                f"{first['limit']:.3g} {first['unit']}, for {first['duration']:.3g} s, longer "
                f"than the grace period of {self.params.grace[first['agent'] - 1]:g} s){more}",
                UserWarning,
                stacklevel=2,
            )


    def record_commands(self, result: SimulationResult, y: NDArray[np.float64],
                        coupling: NDArray[np.float64]) -> None:
        """Replace the command series of ``result.extra`` by those at the couplings applied.

        :meth:`finish_result` evaluates the commands with the formation's consensus over the
        true thetas; a run whose agents heard each other through messages
        (:func:`coopgvf.communication.simulate_with_communication`) applied ``coupling``
        (``k_c c_i`` per sample and agent, shape ``(T, N)``) instead: the turn-rate and roll
        commands depend on it. The demands and the feasibility report do not.
        """
        t = np.asarray(result.t, dtype=float)
        y = np.asarray(y, dtype=float).reshape(len(t), self.state_size)
        series = {k: np.full((len(t), self.n_agents), np.nan) for k in _COMMAND_SERIES}
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            for k in range(len(t)):
                if not np.all(np.isfinite(y[k])):
                    continue
                try:
                    c = self.commands(float(t[k]), y[k], np.asarray(coupling[k], dtype=float))
                except CoopGVFError:
                    continue
                _store_commands(series, k, c)
        for name in _COMMAND_SERIES:
            result.extra[name] = (("time", "agent"), series[name], {"units": _UNITS[name]})


#: The series of :meth:`VehicleSystem.finish_result` taken from the commands, and all units.
_COMMAND_SERIES = ("heading", "speed", "speed_command", "turn_rate_command", "roll_command",
                   "climb_rate_command", "field_speed")
_UNITS = {"heading": "rad", "speed": "m/s", "speed_command": "m/s",
          "turn_rate_command": "rad/s", "roll_command": "rad", "climb_rate_command": "m/s",
          "field_speed": "m/s", "demand_speed": "m/s", "demand_turn_rate": "rad/s",
          "demand_climb_rate": "m/s", "demand_bank": "rad"}


def _store_commands(series: dict[str, NDArray], k: int, c: dict[str, Any]) -> None:
    """Sample ``k`` of the command series from the :meth:`VehicleSystem.commands` ``c``."""
    series["heading"][k] = c["psi"]
    series["speed"][k] = np.sqrt(np.sum(c["xdot"] ** 2, axis=-1))
    series["speed_command"][k] = c["speed"]
    series["turn_rate_command"][k] = c["omega"]
    series["roll_command"][k] = c["roll"]
    series["climb_rate_command"][k] = c["climb"]
    series["field_speed"][k] = c["field_speed"]


def _first_long_run(t: NDArray, bad: NDArray, grace: float) -> tuple[int, int] | None:
    """First run of consecutive True samples lasting more than ``grace`` seconds."""
    idx = np.flatnonzero(bad)
    if len(idx) == 0:
        return None
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    for a, b in zip(starts, ends, strict=True):
        if t[b] - t[a] > grace or (grace == 0):
            return int(a), int(b)
    return None


# ----------------------------------------------------------------------------- a figure


def plot_vehicle_result(result: SimulationResult, *, every: float | None = None, title=None):
    """Trajectories with heading markers, path and coordination errors, speeds and turns.

    Parameters
    ----------
    result : SimulationResult
        Of a :class:`VehicleSystem` (``result.extra`` holds the headings and commands).
    every : float, optional
        Seconds between heading markers (default: a twentieth of the run).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    t = result.t
    n = result.dim
    extra = {k: v[1] for k, v in result.extra.items()}
    heading = extra.get("heading")
    fig = plt.figure(figsize=(12, 8), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=[1.3, 1])
    ax = fig.add_subplot(grid[:, 0], projection="3d" if n == 3 else None)
    every = (t[-1] - t[0]) / 20 if every is None else every
    step = max(1, round(every / max(t[1] - t[0], 1e-12))) if len(t) > 1 else 1
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(result.n_agents):
        col = colours[i % len(colours)]
        p = result.position[:, i]
        ax.plot(*p.T, color=col, lw=1.2, label=f"agent {i + 1}")
        ax.plot(*p[0], "o", color=col, ms=4)
        if heading is not None and np.any(np.isfinite(heading[:, i])):
            k = np.arange(0, len(t), step)
            d = np.stack([np.cos(heading[k, i]), np.sin(heading[k, i])], -1)
            span = np.ptp(result.position[..., :2].reshape(-1, 2), axis=0).max()
            d = d * 0.04 * span
            if n == 2:
                ax.quiver(p[k, 0], p[k, 1], d[:, 0], d[:, 1], color=col, angles="xy",
                          scale_units="xy", scale=1, width=0.004)
            else:  # 3-D arrow heads turn about z and look vertical: short thick ticks
                ax.quiver(p[k, 0], p[k, 1], p[k, 2], 1.5 * d[:, 0], 1.5 * d[:, 1],
                          np.zeros(len(k)), color=col, arrow_length_ratio=0.0, linewidths=2.5)
                ax.plot(*p[k].T, ".", color=col, ms=5)
    ax.plot(*result.target_position.T, "k--", lw=1, label="target")
    if result.path is not None and result.transform is not None:
        period = result.path.period or 2 * np.pi
        ths = np.linspace(0, period, 400)
        zeta = result.target_state[-1]
        curve = result.transform.inverse(result.path.evaluate(ths), zeta, float(t[-1]))
        ax.plot(*curve.T, color="0.5", lw=2, alpha=0.6, label=f"path at t = {t[-1]:g} s")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if n == 3:
        ax.set_zlabel("z (m)")
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"{result.name}: trajectories in {{I}}, heading markers")
    a1 = fig.add_subplot(grid[0, 1])
    a1.semilogy(t, np.maximum(result.path_error, 1e-16))
    if result.edges:
        a1.semilogy(t, np.maximum(np.abs(result.coordination_error), 1e-16), "--")
    a1.set_ylabel("path (m), coordination (--)")
    a1.grid(True, which="both", alpha=0.3)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    if "speed" in extra:
        a2.plot(t, extra["speed"])
        a2.plot(t, extra["demand_speed"], ":", color="0.3", lw=0.8)
    a2.set_ylabel("speed (m/s), demand (:)")
    a2.grid(True, alpha=0.3)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    if n == 3 and "roll_command" in extra:
        a3.plot(t, np.degrees(extra["roll_command"]))
        a3.set_ylabel("roll command (deg)")
    elif "turn_rate_command" in extra:
        a3.plot(t, extra["turn_rate_command"])
        a3.set_ylabel("turn rate command (rad/s)")
    a3.set_xlabel("t (s)")
    a3.grid(True, alpha=0.3)
    feasible = result.attrs.get("feasible")
    if feasible is not None:
        first = result.attrs.get("infeasible_first")
        text = "feasible" if feasible else (
            f"INFEASIBLE: agent {first['agent']} at t = {first['t']:.3g} s ({first['reason']})")
        a1.set_title(text, fontsize=9)
    return fig


def describe_infeasibility(item: dict[str, Any]) -> str:
    """One line for an entry of ``result.attrs["infeasibilities"]``.

    Examples
    --------
    >>> describe_infeasibility({"agent": 1, "t": 0.5, "reason": "speed above v_max",
    ...                         "value": 2.5, "limit": 1.0, "unit": "m/s"})
    'agent 1 from t = 0.5 s: speed above v_max (2.5 m/s > 1 m/s)'
    """
    sign = "<" if "below" in item["reason"] else ">"
    return (f"agent {item['agent']} from t = {item['t']:.3g} s: {item['reason']} "
            f"({item['value']:.3g} {item['unit']} {sign} {item['limit']:.3g} {item['unit']})")
