"""An interactive view of a run as one self-contained HTML file (no server, no network).

The page holds the run as JSON (at most :data:`MAX_SAMPLES` time samples) and a small viewer
written for it: a ``<canvas>`` drawn with the 2-D context, with its own 3-D projection (no
WebGL, nothing loaded from anywhere). It shows the path in ``{P}`` (or in ``{I}``, carried by
the target, at the current time), the agents as dots with fading trails, the formation links
and the target; drag to orbit, wheel to zoom, shift-drag (or right-drag) to pan, double-click
to reset the view, a time slider and a play button (space bar). A 2-D run is shown in the
plane ``z = 0``, seen from above. The page, its style and its script are package data files
in ``coopgvf/outputs/view_page/`` (:func:`page_file`).

After its first drawing the page sets ``window.coopgvfReady = true`` and
``document.body.dataset.agentsDrawn`` to the number of agents drawn (what a headless browser
test waits for).

Examples
--------
>>> import json, re, tempfile
>>> from pathlib import Path
>>> import numpy as np
>>> from coopgvf import (
...     CooperativeSystem, Ellipse, Formation, GuidingField, Unicycle, simulate)
>>> system = CooperativeSystem(
...     GuidingField(Ellipse(2, 1)), Unicycle([0, 0], np.pi / 4, 1.0, "0.5*sin(t)"),
...     positions=[[2, 1], [1, -2]], thetas=[0, 0],
...     formation=Formation(2, [(1, 2)], [np.pi / 4]), k_c=1.0)
>>> result = simulate(system, 1.0, output_interval=0.05)
>>> with tempfile.TemporaryDirectory() as tmp:
...     page = write_view(result, out=Path(tmp) / "view.html").read_text()
>>> data = read_view_data(page)
>>> data["n_agents"], len(data["t"]), data["dim"]
(2, 21, 2)
>>> "http" in page
False
"""

from __future__ import annotations

import functools
import html
import json
import math
import os
import re
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import to_hex
from numpy.typing import NDArray

from coopgvf.base.atomic import atomic_write
from coopgvf.outputs.animation import AnimationError
from coopgvf.outputs.presentation import agent_colors, heading_vectors, path_inertial, path_points

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult
    from coopgvf.model.paths.base import AbstractPath

__all__ = ["MAX_SAMPLES", "page_file", "read_view_data", "sample_indices",
           "view_data", "write_view"]

#: The page holds at most this many time samples of the run.
MAX_SAMPLES = 2000
#: The path in ``{I}`` is stored at this many instants at most (interpolated in between).
MAX_PATH_INSTANTS = 150
#: Points along the path.
PATH_SAMPLES = 160

_DATA_ID = "coopgvf-data"


def sample_indices(n_t: int, max_samples: int = MAX_SAMPLES) -> NDArray[np.intp]:
    """At most ``max_samples`` indices spread evenly over ``range(n_t)``, first and last
    included.

    >>> sample_indices(5, 3).tolist()
    [0, 2, 4]
    """
    if n_t <= 0:
        return np.zeros(0, dtype=np.intp)
    count = max(1, min(int(n_t), int(max_samples)))
    return np.unique(np.round(np.linspace(0, n_t - 1, count)).astype(np.intp))


@functools.cache
def page_file(name: str) -> str:
    """The text of one file of the page, package data in ``coopgvf/outputs/view_page/``:
    ``index.html`` (the page, with ``@NAME@`` where :func:`write_view` puts the title, the
    style, the script and the data), ``view.css`` and ``view.js`` (the viewer).

    >>> page_file("index.html").startswith("<!DOCTYPE html>")
    True
    """
    return (resources.files("coopgvf.outputs") / "view_page" / name).read_text(encoding="utf-8")


def _pad3(a: NDArray) -> NDArray[np.float64]:
    """Points ``(..., 2 or 3)`` as ``(..., 3)`` (z = 0 for 2-D)."""
    a = np.asarray(a, dtype=float)
    if a.shape[-1] == 3:
        return a
    return np.concatenate([a, np.zeros((*a.shape[:-1], 3 - a.shape[-1]))], axis=-1)


def _numbers(a: Any, decimals: int) -> list:
    """A flat JSON list of ``a`` rounded to ``decimals``; non-finite values become null."""
    a = np.round(np.asarray(a, dtype=float).ravel(), decimals)
    values = a.tolist()
    if not np.all(np.isfinite(a)):
        values = [v if math.isfinite(v) else None for v in values]
    return values


def view_data(
    result: SimulationResult,
    path: AbstractPath | None = None,
    *,
    max_samples: int = MAX_SAMPLES,
) -> dict[str, Any]:
    """The JSON-serialisable data the page embeds.

    Arrays of points are flat lists, sample-major, with three coordinates per point
    (``z = 0`` in 2-D): ``agents_inertial[(k * n_agents + i) * 3 + c]``. ``path_moving`` is
    the path in ``{P}`` (None without a path); ``path_inertial`` holds the path in ``{I}`` at
    the samples ``path_inertial["samples"]`` (indices into ``t``; None without a path or a
    transformation).
    """
    import dataclasses

    if len(result.t) == 0:
        raise AnimationError("the run has no samples to view")
    if path is not None:
        result = dataclasses.replace(result, path=path)
    idx = sample_indices(len(result.t), max_samples)
    t = np.asarray(result.t, dtype=float)[idx]
    x_i = _pad3(result.position[idx])
    x_p = _pad3(result.position_moving[idx])
    target = _pad3(result.target_position[idx])
    heading = _pad3(heading_vectors(result)[idx])
    pts = path_points(result, PATH_SAMPLES)
    keys = idx[sample_indices(len(idx), MAX_PATH_INSTANTS)]
    key_pos = np.searchsorted(idx, keys)
    path_i = path_inertial(result, pts, keys)

    finite = np.concatenate([a.reshape(-1, 3) for a in (x_i, x_p, target)])
    finite = finite[np.all(np.isfinite(finite), axis=1)]
    extent = float(np.ptp(finite, axis=0).max()) if len(finite) else 1.0
    decimals = int(np.clip(4 - math.floor(math.log10(max(extent, 1e-12))), 3, 9))
    span = float(t[-1] - t[0])
    return {
        "format": "coopgvf-view",
        "version": 1,
        "name": result.name,
        "dim": result.dim,
        "status": result.status,
        "message": result.message,
        "n_agents": result.n_agents,
        "n_samples": len(idx),
        "t": _numbers(t, 6),
        "edges": [[int(a), int(b)] for a, b in result.edges],
        "colors": [to_hex(c) for c in agent_colors(result.n_agents)],
        "trail": span / 4 if span > 0 else 0.0,
        "agents_inertial": _numbers(x_i, decimals),
        "agents_moving": _numbers(x_p, decimals),
        "target": _numbers(target, decimals),
        "heading": _numbers(heading, 4),
        "path_moving": None if pts is None else _numbers(_pad3(pts), decimals),
        "path_inertial": None if path_i is None else {
            "samples": key_pos.tolist(),
            "points": _numbers(_pad3(path_i), decimals),
        },
    }


def _json_for_script(data: dict[str, Any]) -> str:
    """JSON that is safe inside ``<script>``: no ``<``, ``>`` or ``&`` (escaped as \\uXXXX)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def read_view_data(page: str) -> dict[str, Any]:
    """The data embedded in a page written by :func:`write_view`."""
    match = re.search(
        rf'<script type="application/json" id="{_DATA_ID}">(.*?)</script>', page, re.S
    )
    if match is None:
        raise AnimationError("no coopgvf view data in this page")
    return json.loads(match.group(1))


def write_view(
    result: SimulationResult,
    path: AbstractPath | None = None,
    out: str | os.PathLike = "view.html",
) -> Path:
    """Write the interactive view of ``result`` to the HTML file ``out``.

    Parameters
    ----------
    result : SimulationResult
        The run to show.
    path : AbstractPath, optional
        The path to draw (default ``result.path``; without one, no path is drawn).
    out : str or os.PathLike
        The file to write (atomically; its directory is created).

    Returns
    -------
    pathlib.Path
        The file written: one HTML page with its script and data inline.
    """
    if isinstance(path, str | os.PathLike):
        raise AnimationError(
            "write_view(result, path, out): path is the geometric path to draw (or None); "
            "give the HTML file as out="
        )
    data = view_data(result, path)
    title = f"coopgvf view: {result.name or 'simulation'}"
    parts = {
        "TITLE": html.escape(title),
        "STYLE": page_file("view.css"),
        "SCRIPT": page_file("view.js"),
        "DATA_ID": _DATA_ID,
        "DATA": _json_for_script(data),
    }
    page = re.sub(r"@([A-Z_]+)@", lambda m: parts[m.group(1)], page_file("index.html"))
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(target, lambda tmp: tmp.write_text(page, encoding="utf-8"))
