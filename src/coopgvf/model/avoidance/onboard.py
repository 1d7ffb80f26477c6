"""The safety filter of one agent on board: its command among the neighbours it is given.

:class:`OnboardFilter` filters one agent's command with the simulator's functions
(:func:`coopgvf.model.avoidance.vehicles.filter_commands` on the agent and its neighbours
within the sensing radius, with the agent's pairs only), so that the command is the engine's
for the same agent and neighbours. The neighbours' commands are not known on board, nor
needed: the pair condition is split so that each agent's half involves positions only; they
enter with a zero command and their own programs are not solved.
:func:`neighbour_rows` checks what the caller passes (``coopgvf.model.controller``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coopgvf.errors import CoopGVFError
from coopgvf.model.avoidance.barriers import obstacle_motion
from coopgvf.model.avoidance.config import Avoidance
from coopgvf.model.avoidance.vehicles import check_models, filter_commands, points
from coopgvf.model.vehicles import IntegratorModel, UnicycleModel, VehicleModel, VehicleParams

__all__ = ["OnboardFilter", "neighbour_rows"]

#: Patterns of neighbours' models (integrator or unicycle) whose parameters are kept.
_KEPT = 64


def neighbour_rows(neighbours: ArrayLike | None, dim: int) -> NDArray[np.float64]:
    """The neighbours as rows ``(M, dim + 1)``: position, heading (NaN: none), checked.

    ``neighbours`` is ``(M, dim)`` positions, or in 2-D ``(M, 3)`` with a unicycle's heading
    (NaN: an integrator); None or no rows: none.

    Examples
    --------
    >>> neighbour_rows([[1.0, 2.0]], 2).tolist()
    [[1.0, 2.0, nan]]
    """
    if neighbours is None:
        return np.zeros((0, dim + 1))
    try:
        rows = np.array(neighbours, dtype=float)
    except (TypeError, ValueError):
        raise CoopGVFError(
            f"neighbours must be an array of numbers, one row per neighbour, got "
            f"{type(neighbours).__name__}") from None
    if rows.size == 0:
        return np.zeros((0, dim + 1))
    cols = (dim, dim + 1) if dim == 2 else (dim,)
    if rows.ndim != 2 or rows.shape[1] not in cols:
        shapes = " or ".join(f"(M, {c})" for c in cols)
        raise CoopGVFError(
            f"neighbours must have shape {shapes} (position{', heading' if dim == 2 else ''} "
            f"per row), got shape {rows.shape}")
    if rows.shape[1] == dim:
        rows = np.concatenate([rows, np.full((len(rows), 1), np.nan)], axis=1)
    bad = ~np.isfinite(rows[:, :dim]).all(axis=1) | np.isinf(rows[:, dim])
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise CoopGVFError(
            f"neighbours must be finite (a heading may be NaN: none), got row {k + 1} "
            f"{rows[k, :cols[-1]].tolist()}")
    return rows


class OnboardFilter:
    """The filter of one agent's commands (its model ``vehicle``) by ``avoidance``.

    Parameters
    ----------
    avoidance : Avoidance
    vehicle : VehicleModel
        The agent's model (fixed-wing aircraft are refused, as in the simulator).
    transform : AbstractTransform
        ``{I} -> {P}``, for the obstacles fixed in ``{P}``.
    dim : int
    """

    def __init__(self, avoidance: Avoidance, vehicle: VehicleModel, transform, dim: int):
        if not isinstance(avoidance, Avoidance):
            raise CoopGVFError(f"avoidance must be an Avoidance, got {type(avoidance).__name__}")
        avoidance.check_dim(dim)
        check_models([vehicle.code])
        self.avoidance, self.vehicle, self.transform, self.dim = avoidance, vehicle, transform, dim
        #: Whether an obstacle moves with the target (then :meth:`__call__` needs its state).
        self.moving = any(o.frame == "moving" for o in avoidance.obstacles)
        self._stacks: dict[tuple[bool, ...], VehicleParams] = {}

    def _params(self, psi: NDArray) -> VehicleParams:
        """The models of the agent and of its neighbours (unicycles where a heading is
        given; their bounds do not matter), kept per pattern."""
        steered = tuple(bool(h) for h in ~np.isnan(psi[1:]))
        params = self._stacks.get(steered)
        if params is None:
            params = VehicleParams([self.vehicle] + [UnicycleModel() if s else IntegratorModel()
                                                     for s in steered])
            if len(self._stacks) < _KEPT:
                self._stacks[steered] = params
        return params

    def __call__(self, t: float, x: NDArray, psi: float, velocity: NDArray, turn_rate: float,
                 rows: NDArray, target) -> tuple[NDArray, float, float, int] | None:
        """The filtered ``(velocity, speed, turn_rate, status)``, or None when the command is
        kept as it is.

        Parameters
        ----------
        x, psi : the agent's position and heading (NaN: none).
        velocity, turn_rate : its unfiltered command (the turn rate NaN for an integrator).
        rows : :func:`neighbour_rows`.
        target : callable
            ``target() -> (zeta, zetadot)``, called only when an obstacle moves with it.
        """
        av, n = self.avoidance, self.dim
        xs = np.concatenate([np.asarray(x, dtype=float)[None, :n], rows[:, :n]])
        psis = np.concatenate([[psi], rows[:, n]])
        params = self._params(psis)
        p = points(av, xs, psis, params.code)
        with np.errstate(over="ignore", invalid="ignore"):  # a far neighbour is just far
            d = p[1:] - p[0]
            near = np.sum(d * d, axis=1) < av.sensing_radius**2  # the grid's criterion
        if not av.obstacles and not np.any(near):
            return None  # nothing to keep apart from
        if not np.all(near):  # the others take no part in this agent's program
            keep = np.concatenate([[True], near])
            xs, psis = xs[keep], psis[keep]
            params = self._params(psis)
        zeta, zetadot = target() if self.moving else (None, None)
        centers, velocities = obstacle_motion(av, self.transform, zeta, zetadot, t)
        xdot = np.zeros_like(xs)
        xdot[0] = velocity
        omega = np.zeros(len(xs))
        omega[0] = turn_rate
        m = len(xs) - 1  # the agent's pairs only, sorted as the grid's
        pairs = np.column_stack([np.zeros(m, dtype=np.int64), np.arange(1, m + 1)])
        out_x, out_w, status = filter_commands(av, xs, xdot, centers, velocities,
                                               params=params, psi=psis, omega=omega,
                                               pairs=pairs)
        s = int(status[0])
        if s == 0:
            return None
        v = out_x[0].copy()
        w = float(out_w[0]) if not math.isnan(psi) else turn_rate
        return v, math.sqrt(float(v @ v)), w, s
