"""Feasibility: where the demands of a run exceed the vehicles' limits for too long.

:func:`find_violations` turns the demands at every stored sample
(:meth:`coopgvf.engine.vehicle_system.VehicleSystem.demand`) into the report of a run;
:func:`describe_infeasibility` writes one entry of it as a line.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.model.vehicles.models import VehicleParams

__all__ = ["LIMIT_MARGIN", "describe_infeasibility", "find_violations", "first_long_run"]

#: Relative margin before a demand counts as beyond a limit.
LIMIT_MARGIN = 1e-6


def find_violations(params: VehicleParams, dim: int, t: NDArray[np.float64],
                    dem: dict[str, NDArray[np.float64]]) -> list[dict[str, Any]]:
    """Intervals where a demand exceeds a limit for longer than the agent's grace period.

    Parameters
    ----------
    params : VehicleParams
        The agents' limits.
    dim : int
        2 or 3 (the bank and climb-rate limits are 3-D only).
    t : ndarray, shape (T,)
        The sample times.
    dem : dict of ndarray, shape (T, N)
        ``speed``, ``turn_rate``, ``climb_rate``, ``bank`` at every sample (as
        :meth:`coopgvf.engine.vehicle_system.VehicleSystem.demand` gives them per sample).

    Returns
    -------
    list of dict
        One per agent and reason, sorted by time then agent: ``t``, ``agent`` (from 1),
        ``reason``, ``value`` and ``limit`` (at the worst sample), ``unit``, ``duration``,
        ``t_worst``.

    Examples
    --------
    >>> from coopgvf.model.vehicles.models import UnicycleModel
    >>> p = VehicleParams([UnicycleModel(v_max=1.0, grace=0.5)])
    >>> t = np.linspace(0.0, 2.0, 5)
    >>> dem = {"speed": np.array([[0.5], [2.0], [2.5], [2.0], [0.5]]),
    ...        "turn_rate": np.zeros((5, 1)), "climb_rate": np.full((5, 1), np.nan),
    ...        "bank": np.full((5, 1), np.nan)}
    >>> [(v["agent"], v["reason"], v["t"], v["value"]) for v in find_violations(p, 2, t, dem)]
    [(1, 'speed above v_max', 0.5, 2.5)]
    """
    out = []
    p = params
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
    if dim == 3:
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
            run = first_long_run(t, bad[:, i], p.grace[i])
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


def first_long_run(t: NDArray, bad: NDArray, grace: float) -> tuple[int, int] | None:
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
