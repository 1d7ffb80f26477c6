"""The figure of a sweep: collected errors against a swept parameter (:func:`plot_sweep`)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np


def plottable(ds) -> bool:
    """Whether :func:`plot_sweep` can draw the sweep dataset ``ds`` (a grid of 1 or 2
    numeric parameters, with errors over time or settle times)."""
    params = json.loads(ds.attrs.get("parameters", "[]"))
    return (
        ds.attrs.get("mode") == "grid"
        and 1 <= len(params) <= 2
        and all(np.issubdtype(ds[p].dtype, np.number) for p in params)
        and ("time" in ds.dims or "threshold" in ds.dims)
    )


def plot_sweep(ds, *, x: str | None = None, hue: str | None = None,
               xmarks: Sequence[float] = ()):
    """Collected errors against one swept parameter, one colour per value of another.

    One panel per collected time (the coordination error there, log scale), then one per
    threshold with the times to stay below it (coordination and path errors). ``x``
    defaults to the first parameter and ``hue`` to the second (if any); ``xmarks`` draws
    dotted vertical lines (e.g. a bound on ``x``). Returns a
    :class:`matplotlib.figure.Figure` (not registered with pyplot).
    """
    import matplotlib
    from matplotlib.figure import Figure

    params = json.loads(ds.attrs.get("parameters", "[]"))
    x = x or params[0]
    hue = hue if hue is not None else next((p for p in params if p != x), None)
    xs = ds[x].values.astype(float)
    hues = list(ds[hue].values) if hue else [None]
    colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, max(len(hues), 1)))
    times = list(ds["time"].values) if "time" in ds.dims else []
    thresholds = list(ds["threshold"].values) if "threshold" in ds.dims else []
    panels = len(times) + len(thresholds)
    ncols = min(3, panels)
    nrows = math.ceil(panels / ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.4 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    logx = bool(np.all(xs > 0) and xs.max() / xs.min() > 20)

    def pick(var, h, **sel):
        da = ds[var].sel(**sel)
        return (da.sel({hue: h}) if hue else da).transpose(x).values.astype(float)

    for ax, when in zip(axes, times, strict=False):
        for h, color in zip(hues, colors, strict=True):
            y = pick("coordination_error", h, time=when)
            ax.plot(xs, np.where(y > 0, y, np.nan), "o-", ms=3, color=color,
                    label=f"{hue} = {h:g}" if hue else None)
        ax.set_yscale("log")
        ax.set_title(f"coordination error at t = {when:g} s")
        ax.set_ylabel("max |theta_i - theta_j - delta_ij| (rad)")
    for ax, level in zip(axes[len(times):], thresholds, strict=False):
        for h, color in zip(hues, colors, strict=True):
            ax.plot(xs, pick("coordination_settle_time", h, threshold=level), "o-", ms=3,
                    color=color, label=f"coordination, {hue} = {h:g}" if hue else "coordination")
            ax.plot(xs, pick("path_settle_time", h, threshold=level), "x--", ms=3, lw=0.8,
                    color=color, label="path" if h == hues[0] else None)
        ax.set_title(f"time after which errors stay < {level:g}")
        ax.set_ylabel("time (s); no point: not within the run")
    for ax in axes[:panels]:
        if logx:
            ax.set_xscale("log")
        ax.set_xlabel(x)
        ax.grid(True, which="major", alpha=0.3)
        for mark in xmarks:
            ax.axvline(mark, color="0.4", ls=":", lw=1)
    for ax in axes[panels:]:
        ax.set_visible(False)
    if hue:
        axes[0].legend(fontsize="small")
    if thresholds:
        axes[len(times)].legend(fontsize="x-small")
    fig.suptitle(f"sweep {ds.attrs.get('name', '')}")
    return fig
