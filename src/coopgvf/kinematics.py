"""Target kinematics: the ODEs that produce the moving frame's state ``zeta(t)``.

The target (leader rover, ship, aircraft) evolves by its own, possibly non-holonomic, ODE
``zetadot = h(t, zeta)``; the path's expression in ``{I}`` is then not available in closed form,
which is why the simulation integrates ``zeta`` together with the agents (math.md section 1).

Each kinematics pairs with the transformation that reads its state (``transform()``): the state
layouts are ``(x_d, y_d, psi)`` in the plane and ``(x_d, y_d, z_d, roll, pitch, yaw)`` in space.
Inputs that vary in time (speed, turn rate, body velocity, body rates) are numbers, formula
strings in ``t`` (``"0.5*sin(t)"``), :class:`~coopgvf.formula.Formula` objects or callables.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError, TransformError
from coopgvf.formula import Formula
from coopgvf.rotations import body_to_inertial_zyx, euler_rates_zyx
from coopgvf.transforms import AbstractTransform, Rigid2D, Rigid3D

__all__ = [
    "AbstractKinematics",
    "Aircraft",
    "Prescribed",
    "Static",
    "TimeFunction",
    "Unicycle",
]

TimeLike = float | int | str | Formula | Callable[[float], float]


class TimeFunction:
    """A scalar function of time from a number, a formula in ``t`` or a callable.

    Examples
    --------
    >>> TimeFunction("0.5*sin(t)")(np.pi / 2)
    0.5
    >>> TimeFunction(2)(10.0)
    2.0
    """

    def __init__(self, value: TimeLike, name: str = "value"):
        self.name = name
        self.formula: Formula | None = None
        self._func: Callable[[float], float] | None = None
        self._const: float | None = None
        if isinstance(value, bool):
            raise TransformError(f"{name} must be a number, a formula in t or a callable, got bool")
        if isinstance(value, int | float | np.floating | np.integer):
            self._const = float(value)
            if not np.isfinite(self._const):
                raise TransformError(f"{name} must be finite, got {value!r}")
        elif isinstance(value, str | Formula):
            f = value if isinstance(value, Formula) else Formula(value, ("t",))
            if set(f.variables) - {"t"}:
                raise TransformError(f"{name} must be a formula in t only, got {f.text!r}")
            self.formula = f
            if f.is_constant:
                self._const = f.value()
        elif callable(value):
            self._func = value
        else:
            raise TransformError(
                f"{name} must be a number, a formula in t or a callable, got {type(value).__name__}"
            )

    @property
    def is_constant(self) -> bool:
        return self._const is not None

    def __call__(self, t: float) -> float:
        if self._const is not None:
            return self._const
        if self.formula is not None:
            return float(self.formula(float(t)))
        return float(self._func(t))  # type: ignore[misc]

    def values(self, ts: ArrayLike) -> NDArray[np.float64]:
        """The function at every time of ``ts`` (one numpy call for formulas).

        Examples
        --------
        >>> TimeFunction("2*t").values([0.0, 0.5])
        array([0., 1.])
        """
        ts = np.asarray(ts, dtype=float)
        if self._const is not None:
            return np.full(ts.shape, self._const)
        if self.formula is not None:
            return np.asarray(self.formula(ts), dtype=float)
        return np.array([float(self._func(t)) for t in ts.ravel()]).reshape(ts.shape)  # type: ignore[misc]

    def __repr__(self) -> str:
        if self.formula is not None:
            return repr(self.formula.text)
        return repr(self._const) if self._const is not None else repr(self._func)


def _vec(value, n: int, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise TransformError(f"{name} must be {n} finite numbers, got {value!r}")
    return arr


def _time_vector(value, n: int, name: str) -> tuple[TimeFunction, ...]:
    if isinstance(value, str | Formula) or not isinstance(value, Sequence | np.ndarray):
        raise TransformError(f"{name} must be a list of {n} numbers or formulas in t")
    if len(value) != n:
        raise TransformError(f"{name} must have {n} entries, got {len(value)}")
    return tuple(TimeFunction(v, f"{name}[{k}]") for k, v in enumerate(value))


@dataclass(frozen=True)
class RK4Stages:
    """The target's RK4 over a run: stage states ``zs`` and derivatives ``ks`` of shape
    ``(n, 4, m)`` (``n`` steps done), the states after each step ``states (n + 1, m)``, and
    the error that stopped it early (else None)."""

    zs: NDArray[np.float64]
    ks: NDArray[np.float64]
    states: NDArray[np.float64]
    error: CoopGVFError | None


class AbstractKinematics(ABC):
    """The target's ODE ``zetadot = derivative(t, zeta)``.

    Contract: ``dim`` (2 or 3), ``state_names`` (the layout of ``zeta``), ``initial_state()``
    (shape ``(m,)``), ``derivative(t, zeta)`` (shape ``(m,)``) and ``transform()`` (the
    :class:`~coopgvf.transforms.AbstractTransform` that reads this state, rigid by default).
    """

    dim: int
    state_names: tuple[str, ...]

    @abstractmethod
    def initial_state(self) -> NDArray[np.float64]:
        """``zeta(0)``."""

    @abstractmethod
    def derivative(self, t: float, zeta: ArrayLike) -> NDArray[np.float64]:
        """``zetadot`` at time ``t``."""

    def transform(self) -> AbstractTransform:
        """The rigid transformation attached to this target."""
        return Rigid2D() if self.dim == 2 else Rigid3D()

    @property
    def state_size(self) -> int:
        return len(self.state_names)

    def rk4_stages(self, step: float, n_steps: int) -> RK4Stages:
        """Classical RK4 of the target alone, from ``t = 0`` with ``n_steps`` steps of ``step``.

        The target does not depend on the agents, so a fixed-step run computes its trajectory
        first (:mod:`coopgvf.kernels`). This steps :meth:`derivative`; kinematics whose RK4
        has a closed form over all steps (:class:`Unicycle`) override it.
        """
        h = float(step)
        m = self.state_size
        zs = np.empty((n_steps, 4, m))
        ks = np.empty((n_steps, 4, m))
        states = np.empty((n_steps + 1, m))
        z = self.initial_state().astype(float)
        states[0] = z
        deriv = self.derivative
        for s in range(n_steps):
            t = s * h
            try:
                k1 = deriv(t, z)
                z2 = z + 0.5 * h * k1
                k2 = deriv(t + 0.5 * h, z2)
                z3 = z + 0.5 * h * k2
                k3 = deriv(t + 0.5 * h, z3)
                z4 = z + h * k3
                k4 = deriv(t + h, z4)
            except CoopGVFError as err:
                return RK4Stages(zs[:s], ks[:s], states[: s + 1], err)
            zs[s] = z, z2, z3, z4
            ks[s] = k1, k2, k3, k4
            z = z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            states[s + 1] = z
        return RK4Stages(zs, ks, states, None)


_NAMES = {2: Rigid2D.zeta_names, 3: Rigid3D.zeta_names}


class Static(AbstractKinematics):
    """A target at rest: ``zetadot = 0``.

    Parameters
    ----------
    position : array_like, shape (n,)
    attitude : float or array_like
        Heading (2-D) or ``(roll, pitch, yaw)`` (3-D); zero by default.

    Examples
    --------
    >>> Static([0.0, 0.0]).derivative(1.0, [0.0, 0.0, 0.0])
    array([0., 0., 0.])
    """

    def __init__(self, position: ArrayLike, attitude: ArrayLike | None = None):
        pos = np.asarray(position, dtype=float)
        if pos.shape not in ((2,), (3,)) or not np.all(np.isfinite(pos)):
            raise TransformError(f"position must be 2 or 3 finite numbers, got {position!r}")
        self.dim = int(pos.shape[0])
        n_att = 1 if self.dim == 2 else 3
        att = np.zeros(n_att) if attitude is None else np.atleast_1d(np.asarray(attitude, float))
        att = _vec(att, n_att, "attitude")
        self.state_names = _NAMES[self.dim]
        self._zeta0 = np.concatenate([pos, att])

    def initial_state(self):
        return self._zeta0.copy()

    def derivative(self, t, zeta):
        return np.zeros(len(self.state_names))

    def __repr__(self) -> str:
        return f"Static(zeta0={self._zeta0.tolist()})"


class Unicycle(AbstractKinematics):
    """Planar unicycle: ``xdot = v cos psi, ydot = v sin psi, psidot = omega`` (paper eq. 5-1).

    Parameters
    ----------
    position : array_like, shape (2,)
        Start position in ``{I}``, metres.
    heading : float
        Start heading ``psi`` (radians, from the inertial x axis, counter-clockwise).
    speed, turn_rate : number, formula in ``t`` or callable
        ``v(t)`` in m/s and ``omega(t)`` in rad/s.

    Examples
    --------
    The paper's Simulation 1 target:

    >>> tgt = Unicycle([0.0, 0.0], np.pi / 4, speed=1.0, turn_rate="0.5*sin(t)")
    >>> np.round(tgt.derivative(0.0, tgt.initial_state()), 6)
    array([0.707107, 0.707107, 0.      ])
    """

    dim = 2
    state_names = Rigid2D.zeta_names

    def __init__(self, position: ArrayLike, heading: float, speed: TimeLike, turn_rate: TimeLike):
        self.position = _vec(position, 2, "position")
        self.heading = float(heading)
        if not np.isfinite(self.heading):
            raise TransformError(f"heading must be finite, got {heading!r}")
        self.speed = TimeFunction(speed, "speed")
        self.turn_rate = TimeFunction(turn_rate, "turn_rate")

    def initial_state(self):
        return np.array([*self.position, self.heading])

    def derivative(self, t, zeta):
        psi = zeta[2]
        v = self.speed(t)
        return np.array([v * np.cos(psi), v * np.sin(psi), self.turn_rate(t)])

    def rk4_stages(self, step: float, n_steps: int) -> RK4Stages:
        """RK4 over all steps at once: ``psi`` depends on time only, and ``x``, ``y`` on time
        and ``psi``, so every stage follows from the inputs at the stage times and two
        running sums (the same operations as stepping, in the same order).
        """
        h = float(step)
        t = np.arange(n_steps) * h
        try:
            v1, w1 = self.speed.values(t), self.turn_rate.values(t)
            vm, wm = self.speed.values(t + 0.5 * h), self.turn_rate.values(t + 0.5 * h)
            v4, w4 = self.speed.values(t + h), self.turn_rate.values(t + h)
        except CoopGVFError:  # find the step where it fails, as stepping does
            return super().rk4_stages(step, n_steps)
        x0, y0 = self.position
        psi = np.empty(n_steps + 1)
        psi[0] = self.heading
        psi[1:] = (h / 6.0) * (w1 + 2.0 * wm + 2.0 * wm + w4)
        psi = np.cumsum(psi)  # psi_{s+1} = psi_s + increment, left to right
        p = psi[:-1]
        stage_psi = (p, p + 0.5 * h * w1, p + 0.5 * h * wm, p + h * wm)
        speeds = (v1, vm, vm, v4)
        kx = [v * np.cos(a) for v, a in zip(speeds, stage_psi, strict=True)]
        ky = [v * np.sin(a) for v, a in zip(speeds, stage_psi, strict=True)]
        xs = np.empty(n_steps + 1)
        ys = np.empty(n_steps + 1)
        xs[0], ys[0] = x0, y0
        xs[1:] = (h / 6.0) * (kx[0] + 2.0 * kx[1] + 2.0 * kx[2] + kx[3])
        ys[1:] = (h / 6.0) * (ky[0] + 2.0 * ky[1] + 2.0 * ky[2] + ky[3])
        xs, ys = np.cumsum(xs), np.cumsum(ys)
        x, y = xs[:-1], ys[:-1]
        zs = np.empty((n_steps, 4, 3))
        ks = np.empty((n_steps, 4, 3))
        weights = (0.0, 0.5 * h, 0.5 * h, h)
        for j in range(4):
            prev = (kx[j - 1], ky[j - 1]) if j else (0.0, 0.0)
            zs[:, j, 0] = x + weights[j] * prev[0]
            zs[:, j, 1] = y + weights[j] * prev[1]
            zs[:, j, 2] = stage_psi[j]
            ks[:, j, 0], ks[:, j, 1] = kx[j], ky[j]
        ks[:, :, 2] = np.stack([w1, wm, wm, w4], axis=1)
        states = np.stack([xs, ys, psi], axis=1)
        return RK4Stages(zs, ks, states, None)

    def __repr__(self) -> str:
        return (
            f"Unicycle(position={self.position.tolist()}, heading={self.heading}, "
            f"speed={self.speed!r}, turn_rate={self.turn_rate!r})"
        )


class Aircraft(AbstractKinematics):
    """Rigid body in space driven by body velocity and body rates (paper eqs. 49-50).

    ``I Xdot_d = C (u, v, w)`` with ``C = Rz(yaw) Ry(pitch) Rx(roll)``, and the Z-Y-X Euler
    rates from the body rates ``(p, q, r)`` (:func:`~coopgvf.rotations.euler_rates_zyx`).

    Parameters
    ----------
    position : array_like, shape (3,)
    attitude : array_like, shape (3,)
        ``(roll, pitch, yaw)`` at ``t = 0``, radians.
    body_velocity : sequence of 3
        ``(u, v, w)``, m/s, each a number, formula in ``t`` or callable.
    body_rates : sequence of 3
        ``(p, q, r)``, rad/s.

    Raises
    ------
    AttitudeSingularityError
        From :meth:`derivative` when the pitch comes within 1e-3 rad of ``+-pi/2``.

    Examples
    --------
    >>> ac = Aircraft([0, 0, 1], [0, 0, np.pi / 4], [1, 0, 0], [0, 0, 0])
    >>> np.round(ac.derivative(0.0, ac.initial_state())[:3], 6)
    array([0.707107, 0.707107, 0.      ])
    """

    dim = 3
    state_names = Rigid3D.zeta_names

    def __init__(self, position, attitude, body_velocity, body_rates):
        self.position = _vec(position, 3, "position")
        self.attitude = _vec(attitude, 3, "attitude")
        self.body_velocity = _time_vector(body_velocity, 3, "body_velocity")
        self.body_rates = _time_vector(body_rates, 3, "body_rates")

    def initial_state(self):
        return np.concatenate([self.position, self.attitude])

    def derivative(self, t, zeta):
        att = np.asarray(zeta[3:6], dtype=float)
        uvw = np.array([f(t) for f in self.body_velocity])
        pqr = np.array([f(t) for f in self.body_rates])
        return np.concatenate([body_to_inertial_zyx(att) @ uvw, euler_rates_zyx(att, pqr)])

    def rk4_stages(self, step: float, n_steps: int) -> RK4Stages:
        """RK4 with the attitude stepped alone and the position summed over all steps.

        The attitude's ODE involves only the attitude and the body rates, and the position's
        rate only the attitude and the body velocity: the attitude is stepped (its ODE is
        nonlinear), then every position stage follows from the attitude stages with one
        batched rotation and a running sum (the same operations as stepping the whole state).
        """
        h = float(step)
        t = np.arange(n_steps) * h
        try:
            grids = (t, t + 0.5 * h, t + h)
            uvw = [np.stack([f.values(g) for f in self.body_velocity], axis=-1) for g in grids]
            pqr = [np.stack([f.values(g) for f in self.body_rates], axis=-1) for g in grids]
        except CoopGVFError:  # find the step where it fails, as stepping does
            return super().rk4_stages(step, n_steps)
        stage_uvw = np.stack([uvw[0], uvw[1], uvw[1], uvw[2]], axis=1)  # (n, 4, 3)
        stage_pqr = (pqr[0], pqr[1], pqr[1], pqr[2])
        att_z = np.empty((n_steps, 4, 3))
        att_k = np.empty((n_steps, 4, 3))
        att = np.empty((n_steps + 1, 3))
        a = self.attitude.astype(float)
        att[0] = a
        n, error = n_steps, None
        for s in range(n_steps):
            try:
                k1 = euler_rates_zyx(a, stage_pqr[0][s])
                a2 = a + 0.5 * h * k1
                k2 = euler_rates_zyx(a2, stage_pqr[1][s])
                a3 = a + 0.5 * h * k2
                k3 = euler_rates_zyx(a3, stage_pqr[2][s])
                a4 = a + h * k3
                k4 = euler_rates_zyx(a4, stage_pqr[3][s])
            except CoopGVFError as err:
                n, error = s, err
                break
            att_z[s] = a, a2, a3, a4
            att_k[s] = k1, k2, k3, k4
            a = a + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            att[s + 1] = a
        rot = body_to_inertial_zyx(att_z[:n])  # (n, 4, 3, 3)
        kx = np.matmul(rot, stage_uvw[:n, :, :, None])[..., 0]  # (n, 4, 3)
        pos = np.empty((n + 1, 3))
        pos[0] = self.position
        pos[1:] = (h / 6.0) * (kx[:, 0] + 2.0 * kx[:, 1] + 2.0 * kx[:, 2] + kx[:, 3])
        pos = np.cumsum(pos, axis=0)  # X_{s+1} = X_s + increment, step after step
        x = pos[:-1]
        zs = np.empty((n, 4, 6))
        zs[:, :, 3:] = att_z[:n]
        zs[:, 0, :3] = x
        zs[:, 1, :3] = x + 0.5 * h * kx[:, 0]
        zs[:, 2, :3] = x + 0.5 * h * kx[:, 1]
        zs[:, 3, :3] = x + h * kx[:, 2]
        ks = np.concatenate([kx, att_k[:n]], axis=-1)
        states = np.concatenate([pos, att[: n + 1]], axis=-1)
        return RK4Stages(zs, ks, states, error)

    def __repr__(self) -> str:
        return (
            f"Aircraft(position={self.position.tolist()}, attitude={self.attitude.tolist()}, "
            f"body_velocity={list(self.body_velocity)}, body_rates={list(self.body_rates)})"
        )


class Prescribed(AbstractKinematics):
    """A target whose state is a given function of time, ``zeta(t)``, with exact derivative.

    Parameters
    ----------
    state : sequence of str or Formula
        One formula in ``t`` per state entry: ``(x_d, y_d, psi)`` in 2-D or
        ``(x_d, y_d, z_d, roll, pitch, yaw)`` in 3-D. Derivatives come from sympy.

    Examples
    --------
    A target circling the origin once every 2 pi seconds, facing along its motion:

    >>> tgt = Prescribed(["5*cos(t)", "5*sin(t)", "t + pi/2"])
    >>> np.round(tgt.derivative(0.0, tgt.initial_state()), 12) + 0.0
    array([0., 5., 1.])
    """

    def __init__(self, state: Sequence[str | Formula | float]):
        if isinstance(state, str) or len(state) not in (3, 6):
            raise TransformError(
                "a prescribed target needs 3 formulas (x_d, y_d, psi) or 6 "
                f"(x_d, y_d, z_d, roll, pitch, yaw), got {state!r}"
            )
        self.dim = 2 if len(state) == 3 else 3
        self.state_names = _NAMES[self.dim]
        self.formulas = tuple(
            s if isinstance(s, Formula) else Formula(s if isinstance(s, str) else float(s), ("t",))
            for s in state
        )
        self._rates = tuple(f.derivative("t") for f in self.formulas)

    def state(self, t: float) -> NDArray[np.float64]:
        """The prescribed ``zeta(t)``."""
        return np.array([float(f(float(t))) for f in self.formulas])

    def initial_state(self):
        return self.state(0.0)

    def derivative(self, t, zeta):
        return np.array([float(f(float(t))) for f in self._rates])

    def __repr__(self) -> str:
        return f"Prescribed({[f.text for f in self.formulas]!r})"
