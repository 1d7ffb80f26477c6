"""The cooperative moving-path-following problem as one ODE system.

The state is ``y = (zeta, I X_1..I X_N, theta_1..theta_N)``: the target's kinematics and every
agent's position and virtual coordinate, integrated together (the path's expression in
``{I}`` is not available in closed form for a non-holonomic target). The right-hand side is
vectorised over agents.

This module holds the system only; the engines that integrate it are in
:mod:`coopgvf.engine.solvers` and the entry points in :mod:`coopgvf.engine.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance import Avoidance, obstacle_motion
from coopgvf.model.avoidance.vehicles import filter_commands
from coopgvf.model.field import GuidingField, inertial_command
from coopgvf.model.formation import Formation
from coopgvf.model.targets import AbstractKinematics
from coopgvf.model.transforms import AbstractTransform

__all__ = ["CooperativeSystem"]


@dataclass
class CooperativeSystem:
    """Everything that defines a cooperative moving-path-following problem.

    Parameters
    ----------
    field : GuidingField
        The non-singular field in ``{P}`` (path and gains ``K``, ``G``).
    kinematics : AbstractKinematics
        The target's ODE, which produces ``zeta(t)``.
    positions : array_like, shape (N, n)
        Agents' initial positions in ``{I}``.
    thetas : array_like, shape (N,)
        Agents' initial virtual coordinates.
    formation : Formation, optional
        Communication graph and offsets; required when ``N > 1`` and ``k_c > 0``.
    k_c : float
        Coordination gain (``>= 0``).
    transform : AbstractTransform, optional
        ``{I} -> {P}``; by default the rigid frame of the kinematics.
    avoidance : Avoidance, optional
        The safety filter (:mod:`coopgvf.model.avoidance`): every agent's velocity command is
        the one closest to the field's that keeps the separation and clears the obstacles.
        None: the field's command itself.

    Examples
    --------
    >>> import numpy as np
    >>> from coopgvf import Ellipse, GuidingField, Unicycle, Formation
    >>> sys_ = CooperativeSystem(
    ...     GuidingField(Ellipse(2, 1)),
    ...     Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
    ...     positions=[[2.0, 1.0], [1.0, -2.0]], thetas=[0.0, 0.0],
    ...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
    >>> sys_.rhs(0.0, sys_.initial_state()).shape
    (9,)
    """

    field: GuidingField
    kinematics: AbstractKinematics
    positions: ArrayLike
    thetas: ArrayLike
    formation: Formation | None = None
    k_c: float = 0.0
    transform: AbstractTransform | None = None
    avoidance: Avoidance | None = None

    def __post_init__(self) -> None:
        if self.transform is None:
            self.transform = self.kinematics.transform()
        n = self.field.dim
        for name, obj in (("kinematics", self.kinematics), ("transform", self.transform)):
            if obj.dim != n:
                raise CoopGVFError(
                    f"the path is {n}-D but the {name} is {obj.dim}-D; they must agree"
                )
        if self.transform.zeta_size != self.kinematics.state_size:
            raise CoopGVFError(
                f"the transform reads a state of {self.transform.zeta_size} entries "
                f"{self.transform.zeta_names} but the kinematics produce "
                f"{self.kinematics.state_size} {self.kinematics.state_names}"
            )
        x = np.asarray(self.positions, dtype=float)
        if x.ndim != 2 or x.shape[1] != n or x.shape[0] < 1:
            raise CoopGVFError(
                f"positions must have shape (N, {n}) with N >= 1, got {np.shape(self.positions)}"
            )
        th = np.asarray(self.thetas, dtype=float).reshape(-1)
        if th.shape != (x.shape[0],):
            raise CoopGVFError(f"thetas must have {x.shape[0]} entries, got {th.shape[0]}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(th))):
            raise CoopGVFError("initial positions and thetas must be finite")
        self.positions, self.thetas = x, th
        k_c = float(self.k_c)
        if not np.isfinite(k_c) or k_c < 0:
            raise CoopGVFError(f"k_c must be a finite number >= 0, got {self.k_c!r}")
        self.k_c = k_c
        if self.avoidance is not None:
            if not isinstance(self.avoidance, Avoidance):
                raise CoopGVFError(f"avoidance must be an Avoidance, got "
                                   f"{type(self.avoidance).__name__}")
            self.avoidance.check_dim(n)
        if self.formation is not None and self.formation.n_agents != x.shape[0]:
            raise CoopGVFError(
                f"the formation has {self.formation.n_agents} agents but {x.shape[0]} "
                "positions were given"
            )

    # -- layout ---------------------------------------------------------------------------
    @property
    def n_agents(self) -> int:
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        return self.field.dim

    @property
    def state_size(self) -> int:
        return self.kinematics.state_size + self.n_agents * (self.dim + 1)

    def initial_state(self) -> NDArray[np.float64]:
        """``y(0) = (zeta0, I X_1..I X_N, theta_1..theta_N)``."""
        return np.concatenate(
            [self.kinematics.initial_state(), self.positions.ravel(), self.thetas]
        )

    def split(self, y: NDArray[np.float64]):
        """``(zeta, X (..., N, n), theta (..., N))`` views of a state or a stack of states."""
        m, n, N = self.kinematics.state_size, self.dim, self.n_agents
        zeta = y[..., :m]
        x = y[..., m : m + N * n].reshape(y.shape[:-1] + (N, n))
        theta = y[..., m + N * n :]
        return zeta, x, theta

    # -- dynamics -------------------------------------------------------------------------
    def rhs(self, t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dy/dt``: the target's kinematics and every agent's command, vectorised."""
        zeta, x, theta = self.split(y)
        zetadot = self.kinematics.derivative(t, zeta)
        coord = None
        if self.formation is not None and self.k_c:
            coord = self.formation.consensus(theta)
        u, thetadot = inertial_command(
            self.field, self.transform, x, theta, zeta, zetadot, t, coord, self.k_c
        )
        if self.avoidance is not None:
            u = self.avoid(t, x, zeta, zetadot, u)[0]
        return np.concatenate([zetadot, u.ravel(), thetadot])

    def avoid(self, t: float, x, zeta, zetadot, xdot, *, params=None, psi=None, omega=None):
        """The safety filter of :attr:`avoidance` on the commands ``xdot`` (and, for
        unicycles, ``omega``) at positions ``x``: ``(xdot, omega, status)``
        (:func:`coopgvf.model.avoidance.vehicles.filter_commands`)."""
        av = self.avoidance
        centers, velocities = obstacle_motion(av, self.transform, zeta, zetadot, t)
        return filter_commands(av, x, xdot, centers, velocities, params=params, psi=psi,
                               omega=omega)

    def avoidance_status(self, t: float, y: NDArray[np.float64]) -> NDArray[np.int64]:
        """Each agent's filter status at state ``y`` (0 unchanged, 1 changed, 2 infeasible)."""
        zeta, x, theta = self.split(y)
        zetadot = self.kinematics.derivative(t, zeta)
        coord = None
        if self.formation is not None and self.k_c:
            coord = self.formation.consensus(theta)
        u, _ = inertial_command(
            self.field, self.transform, x, theta, zeta, zetadot, t, coord, self.k_c
        )
        return self.avoid(t, x, zeta, zetadot, u)[2]
