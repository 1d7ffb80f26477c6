"""The contract every transformation implements: :class:`AbstractTransform`, and the
invertibility check of its Jacobian."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import SingularJacobianError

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
