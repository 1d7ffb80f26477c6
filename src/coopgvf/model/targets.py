"""Target kinematics: the ODEs that produce the moving frame's state ``zeta(t)``.

The target (leader rover, ship, aircraft) evolves by its own, possibly non-holonomic, ODE
``zetadot = h(t, zeta)``; the path's expression in ``{I}`` is then not available in closed form,
which is why the simulation integrates ``zeta`` together with the agents (docs/theory.md section 1).

Each kinematics pairs with the transformation that reads its state (``transform()``): the state
layouts are ``(x_d, y_d, psi)`` in the plane and ``(x_d, y_d, z_d, roll, pitch, yaw)`` in space.
Inputs that vary in time (speed, turn rate, body velocity, body rates) are numbers, formula
strings in ``t`` (``"0.5*sin(t)"``), :class:`~coopgvf.model.formula.Formula` objects or callables.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import TransformError
from coopgvf.model.formula import Formula
from coopgvf.model.rotations import body_to_inertial_zyx, euler_rates_zyx
from coopgvf.model.transforms import AbstractTransform, Rigid2D, Rigid3D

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


class AbstractKinematics(ABC):
    """The target's ODE ``zetadot = derivative(t, zeta)``.

    Contract: ``dim`` (2 or 3), ``state_names`` (the layout of ``zeta``), ``initial_state()``
    (shape ``(m,)``), ``derivative(t, zeta)`` (shape ``(m,)``) and ``transform()`` (the
    :class:`~coopgvf.model.transforms.AbstractTransform` that reads this state, rigid by default).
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

    def __repr__(self) -> str:
        return (
            f"Unicycle(position={self.position.tolist()}, heading={self.heading}, "
            f"speed={self.speed!r}, turn_rate={self.turn_rate!r})"
        )


class Aircraft(AbstractKinematics):
    """Rigid body in space driven by body velocity and body rates (paper eqs. 49-50).

    ``I Xdot_d = C (u, v, w)`` with ``C = Rz(yaw) Ry(pitch) Rx(roll)``, and the Z-Y-X Euler
    rates from the body rates ``(p, q, r)`` (:func:`~coopgvf.model.rotations.euler_rates_zyx`).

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
