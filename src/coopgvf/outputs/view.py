"""An interactive view of a run as one self-contained HTML file, drawn by plotly.js.

The page holds plotly.js itself (from the ``plotly`` package, the ``view`` extra: nothing is
loaded from anywhere when it opens) and the run's figure as JSON
(:mod:`coopgvf.outputs.view_figure`): the scene in ``{I}`` and in ``{P}`` (2-D axes with equal
scales, or 3-D scenes to orbit and zoom), the agents drawn with their attitude, the path and
coordination errors and theta over time with a cursor at the current time, play / pause and
a time slider, values on hover, a legend whose entries hide and show, and plotly's own PNG
export (the camera icon). A swarm or a long run is decimated, and the page says so. The page's
template, style and start-up script are package data files in ``coopgvf/outputs/view_page/``
(:func:`page_file`).

After its first drawing the page sets ``window.coopgvfReady = true`` and
``document.body.dataset.agentsDrawn`` to the number of agents drawn (what a headless browser
test waits for).

Examples
--------
>>> import tempfile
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
>>> data["n_agents"], len(data["frame_samples"]), data["dim"], data["note"]
(2, 21, 2, '')
>>> len(data["figure"]["frames"])
21
"""

from __future__ import annotations

import dataclasses
import functools
import html
import json
import os
import re
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from coopgvf.base.atomic import atomic_write
from coopgvf.outputs.animation import AnimationError
from coopgvf.outputs.view_figure import choose, sample_indices, view_figure

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult
    from coopgvf.model.paths.base import AbstractPath

__all__ = ["page_file", "plotly_js", "read_view_data", "sample_indices", "view_data",
           "write_view"]

_DATA_ID = "coopgvf-data"


@functools.cache
def page_file(name: str) -> str:
    """The text of one file of the page, package data in ``coopgvf/outputs/view_page/``:
    ``index.html`` (the page, with ``@NAME@`` where :func:`write_view` puts the title, the
    note, the style, plotly.js, the script and the data), ``view.css`` and ``boot.js`` (which
    hands the figure to plotly.js).

    >>> page_file("index.html").startswith("<!DOCTYPE html>")
    True
    """
    return (resources.files("coopgvf.outputs") / "view_page" / name).read_text(encoding="utf-8")


@functools.cache
def plotly_js() -> str:
    """plotly.js, minified, as the installed ``plotly`` package ships it (the ``view`` extra)."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def view_data(
    result: SimulationResult,
    path: AbstractPath | None = None,
) -> dict[str, Any]:
    """The JSON-serialisable data the page embeds: what it shows of the run (1-based agent
    numbers ``agents_drawn``, the indices of the samples shown as frames ``frame_samples``,
    the decimation ``note``) and the plotly ``figure`` (``data``, ``layout``, ``frames``,
    ``config``)."""
    if len(result.t) == 0:
        raise AnimationError("the run has no samples to view")
    if path is not None:
        result = dataclasses.replace(result, path=path)
    choice = choose(result)
    status = "" if result.status == "success" else f" ({result.status}: {result.message})"
    title = f"coopgvf view: {result.name or 'simulation'}{status}"
    return {
        "format": "coopgvf-view",
        "version": 2,
        "name": result.name,
        "dim": result.dim,
        "status": result.status,
        "message": result.message,
        "n_agents": result.n_agents,
        "n_samples": len(result.t),
        "agents_drawn": [int(i) + 1 for i in choice.drawn],
        "frame_samples": choice.frames.tolist(),
        "theta_unit": result.theta_unit,
        "note": choice.note(result),
        "figure": view_figure(result, title, choice),
    }


def _json_for_script(data: dict[str, Any]) -> str:
    """JSON that is safe inside ``<script>``: no ``<``, ``>`` or ``&`` (escaped as \\uXXXX)."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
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
        The file written: one HTML page with plotly.js, its script and the data inline.
    """
    if isinstance(path, str | os.PathLike):
        raise AnimationError(
            "write_view(result, path, out): path is the geometric path to draw (or None); "
            "give the HTML file as out="
        )
    data = view_data(result, path)
    parts = {
        "TITLE": html.escape(f"coopgvf view: {result.name or 'simulation'}"),
        "NOTE": html.escape(data["note"]),
        "STYLE": page_file("view.css"),
        "PLOTLY": plotly_js(),
        "SCRIPT": page_file("boot.js"),
        "DATA_ID": _DATA_ID,
        "DATA": _json_for_script(data),
    }
    page = re.sub(r"@([A-Z_]+)@", lambda m: parts[m.group(1)], page_file("index.html"))
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(target, lambda tmp: tmp.write_text(page, encoding="utf-8"))
