"""Assemble a run's result from its stored states: the engine's last step.

Every engine (:mod:`coopgvf.engine.solvers`, the communication loop, the aircraft flight loop)
stores the states ``y`` at the output times; :func:`build_result` computes the derived
quantities (positions in ``{P}``, path errors, field norms, coordination errors;
:mod:`coopgvf.engine.derived`) and lets the system add its own series (``finish_result``, e.g. the
headings and commands of :class:`~coopgvf.engine.vehicle_system.VehicleSystem`). The result module
itself
knows nothing of systems.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from coopgvf.engine.derived import edge_error_series, field_series
from coopgvf.engine.result import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.system import CooperativeSystem

__all__ = ["build_result", "build_results"]


def build_result(
    system: CooperativeSystem,
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    *,
    status: str,
    message: str,
    nfev: int,
    wall_time: float,
    method: str,
    name: str = "",
) -> SimulationResult:
    """Compute the derived quantities of a run from its stored states ``y (n_t, size)``."""
    zeta, x, theta = system.split(y)
    derived = field_series(system.field, system.transform, t, zeta, x, theta)
    return _assemble(system, t, y, (zeta, x, theta), derived, None, status=status,
                     message=message, nfev=nfev, wall_time=wall_time, method=method, name=name)


def build_results(
    systems: Sequence[CooperativeSystem],
    runs: Sequence[tuple],
    *,
    wall_time: float,
    method: str,
    names: Sequence[str],
) -> list[SimulationResult]:
    """:func:`build_result` for the runs of a batch, ``runs[k] = (t, y, status, message,
    nfev)``.

    Runs that share the field, the frame and the target's samples (random starts, other
    agents) have their derived quantities computed together, as one swarm, then split: the
    same numbers as run by run, without a pass of per-run overheads for each of thousands of
    small runs.
    """
    groups: dict[tuple, list[int]] = {}
    split = []
    for k, (sys_, (t, y, *_)) in enumerate(zip(systems, runs, strict=True)):
        zeta, x, theta = sys_.split(y)
        split.append((zeta, x, theta))
        tf = sys_.transform
        frame = type(tf) if type(tf).__name__ in ("Rigid2D", "Rigid3D") else id(tf)
        key = (id(sys_.field), frame, np.asarray(t, dtype=float).tobytes(),
               np.ascontiguousarray(zeta).tobytes())
        groups.setdefault(key, []).append(k)
    derived: list = [None] * len(systems)
    coords: list = [None] * len(systems)
    for members in groups.values():
        first = systems[members[0]]
        t = runs[members[0]][0]
        zeta = split[members[0]][0]
        x = np.concatenate([split[k][1] for k in members], axis=1)
        theta = np.concatenate([split[k][2] for k in members], axis=1)
        x_p, path_error, field_norm = field_series(first.field, first.transform, t, zeta, x,
                                                   theta)
        start = 0
        for k in members:
            stop = start + systems[k].n_agents
            derived[k] = (x_p[:, start:stop], path_error[:, start:stop],
                          field_norm[:, start:stop])
            start = stop
        by_formation: dict[int, list[int]] = {}  # runs of one graph: edge errors together
        for k in members:
            if systems[k].formation is not None:
                by_formation.setdefault(id(systems[k].formation), []).append(k)
        for same in by_formation.values():
            stacked = np.stack([split[k][2] for k in same])  # (runs, n_t, N)
            errors = systems[same[0]].formation.edge_errors(stacked)
            for j, k in enumerate(same):
                coords[k] = errors[j]
    return [
        _assemble(sys_, t, y, split[k], derived[k], coords[k], status=st, message=msg,
                  nfev=nfev, wall_time=wall_time, method=method, name=names[k])
        for k, (sys_, (t, y, st, msg, nfev)) in enumerate(zip(systems, runs, strict=True))
    ]


def _assemble(
    system: CooperativeSystem,
    t: NDArray[np.float64],
    y: NDArray[np.float64],
    states: tuple,
    derived: tuple,
    coord: NDArray[np.float64] | None,
    **fields: Any,
) -> SimulationResult:
    """The result of one run from its states ``(zeta, x, theta)``, its ``(x_p, path_error,
    field_norm)`` and its edge errors (computed here when ``None``)."""
    zeta, x, theta = states
    x_p, path_error, field_norm = derived
    form = system.formation
    if form is not None:
        coord = edge_error_series(form, theta) if coord is None else coord
        edges, offsets = form.edges, form.offsets
    else:
        coord = np.zeros((len(t), 0))
        edges, offsets = (), np.zeros(0)
    fld = system.field
    result = SimulationResult(
        t=np.asarray(t, dtype=float),
        position=x,  # views of the stored states: no copies of the size of the run
        position_moving=x_p,
        theta=theta,
        target_state=zeta,
        path_error=path_error,
        coordination_error=coord,
        field_norm=field_norm,
        edges=tuple(edges),
        offsets=np.asarray(offsets, dtype=float),
        path=fld.path,
        transform=system.transform,
        **fields,
    )
    if fld.path.period is not None:  # one lap of theta, to read coordination errors by
        result.attrs["theta_period"] = float(fld.path.period)
    finish = getattr(system, "finish_result", None)  # e.g. vehicle models add their series
    if finish is not None:
        finish(result, y)
    if getattr(system, "avoidance", None) is not None:
        from coopgvf.engine.avoidance_measures import record_avoidance

        record_avoidance(system, result, y)
    return result
