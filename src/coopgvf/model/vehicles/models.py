"""The vehicle models: the parameters and limits of one agent (docs/theory.md section 9).

:class:`IntegratorModel`, :class:`UnicycleModel` and :class:`FixedWingModel`, their names in a
scenario file (:data:`MODELS`) and :class:`VehicleParams`, a list of models as per-agent
arrays for the vectorised laws (:mod:`coopgvf.model.vehicles.laws`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from coopgvf.errors import CoopGVFError

__all__ = [
    "GRAVITY",
    "MODELS",
    "FixedWingModel",
    "IntegratorModel",
    "UnicycleModel",
    "VehicleModel",
    "VehicleParams",
]

#: Standard gravity, m/s^2 (coordinated turn of a fixed-wing aircraft).
GRAVITY = 9.80665

_INTEGRATOR, _UNICYCLE, _FIXED_WING = 0, 1, 2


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
