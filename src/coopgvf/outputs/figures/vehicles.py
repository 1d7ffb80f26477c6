"""The figure of a vehicle run: trajectories with heading markers, errors, speeds, turns.

:func:`plot_vehicle_result` (matplotlib, the outputs layer), for the result of a
:class:`~coopgvf.engine.vehicle_system.VehicleSystem`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["plot_vehicle_result"]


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
    from coopgvf.model.aviation import roll_right_wing_down

    extra = {k: v[1] for k, v in result.extra.items()}
    attrs = {k: (v[2] if len(v) > 2 else {}) for k, v in result.extra.items()}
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
        # aviation's sign for aircraft: positive right wing down (coopgvf.model.aviation)
        a3.plot(t, np.degrees(roll_right_wing_down(extra["roll_command"],
                                                   attrs["roll_command"])))
        a3.set_ylabel("roll command (deg, right wing down)")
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
