"""How the view draws an agent: its attitude, read from the run, and a small wing outline.

Everything the view knows about an agent's orientation is in this module, so that a change of
the run's conventions is one change here:

- :func:`agent_attitude` reads the heading, pitch and roll of every agent from the run's
  labelled series (``result.extra``), by their names and attributes: the nose's ``yaw`` (else the
  ``heading`` of the ground velocity), ``pitch`` and ``roll`` (else ``roll_command``). A series
  whose ``long_name`` says it is measured from north, clockwise, is turned into the view's
  convention; so is a roll whose ``long_name`` says it is positive left wing down. Without a
  series the heading (and in 3-D the pitch) is that of the motion itself, the roll 0.
- :func:`wing_outline` draws one arrow-shaped wing per agent, oriented by those angles.

The view's convention: heading ``psi`` from the x axis (east), counter-clockwise; pitch nose
up; roll ``phi`` positive right wing down. In 2-D the outline is seen from above, so a banked
wing looks shorter.

Examples
--------
>>> import numpy as np
>>> outline = wing_outline(np.zeros((1, 1, 3)), np.array([[np.pi / 2]]), np.zeros((1, 1)),
...                        np.zeros((1, 1)), 1.0)
>>> np.round(outline[0, 0, 0], 6).tolist()  # the nose, pointing north (+y)
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.engine.result import SimulationResult

__all__ = ["OUTLINE", "agent_attitude", "wing_outline"]

#: The wing's outline in body axes (forward, left), in units of the glyph's size: nose, left
#: tip, tail notch, right tip, nose again (a closed line).
OUTLINE = np.array([[1.0, 0.0], [-0.7, 0.75], [-0.35, 0.0], [-0.7, -0.75], [1.0, 0.0]])


def _series(result: SimulationResult, name: str, rows: NDArray, cols: NDArray
            ) -> tuple[NDArray, str] | None:
    """The ``(time, agent)`` series ``name`` of ``result.extra`` at ``rows`` and ``cols``, and
    its long name (lower case), or None."""
    entry = result.extra.get(name)
    if entry is None or tuple(entry[0]) != ("time", "agent"):
        return None
    values = np.asarray(entry[1])
    if values.shape != (len(result.t), result.n_agents):
        return None
    values = np.asarray(values[rows][:, cols], dtype=float)
    if not np.any(np.isfinite(values)):
        return None
    attrs = entry[2] if len(entry) > 2 else {}
    if str(attrs.get("units", "rad")).lower().startswith("deg"):
        values = np.radians(values)
    return values, str(attrs.get("long_name", "")).lower()


def _from_north_clockwise(long_name: str) -> bool:
    """Whether a heading's long name says it is measured from north, clockwise (aviation)."""
    return "north" in long_name and "clockwise" in long_name.replace("counter-clockwise", "")


def _right_wing_down(long_name: str) -> bool:
    """Whether a roll's long name says it is positive right wing down (the first of "right
    wing down" and "left wing down" it names); without either, the guidance's sign (positive
    into a counter-clockwise turn, left wing down) of coopgvf's ``roll_command``."""
    right, left = long_name.find("right wing down"), long_name.find("left wing down")
    return right >= 0 and (left < 0 or right < left)


def agent_attitude(
    result: SimulationResult, rows: NDArray | None = None, cols: NDArray | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Heading, pitch and roll ``(len(rows), len(cols))`` of the agents ``cols`` at the samples
    ``rows`` (default all), in the view's convention (heading from x counter-clockwise, pitch
    nose up, roll positive right wing down), rad."""
    n_t = len(result.t)
    rows = np.arange(n_t) if rows is None else np.asarray(rows, dtype=np.intp)
    cols = np.arange(result.n_agents) if cols is None else np.asarray(cols, dtype=np.intp)
    t = np.asarray(result.t, dtype=float)
    before, after = np.maximum(rows - 1, 0), np.minimum(rows + 1, n_t - 1)
    position = np.asarray(result.position)
    step = (position[after][:, cols] - position[before][:, cols]).astype(float)
    dt = (t[after] - t[before])[:, None, None]
    velocity = np.divide(step, dt, out=np.zeros_like(step), where=dt > 0)
    heading = np.arctan2(velocity[..., 1], velocity[..., 0])
    pitch = np.zeros(heading.shape)
    if result.dim == 3:
        pitch = np.arctan2(velocity[..., 2], np.hypot(velocity[..., 0], velocity[..., 1]))
    found = _series(result, "yaw", rows, cols) or _series(result, "heading", rows, cols)
    if found is not None:
        values, long_name = found
        heading = np.pi / 2 - values if _from_north_clockwise(long_name) else values
    found = _series(result, "pitch", rows, cols)
    if found is not None and result.dim == 3:
        pitch = found[0]
    roll = np.zeros(heading.shape)
    found = _series(result, "roll", rows, cols) or _series(result, "roll_command", rows, cols)
    if found is not None:
        values, long_name = found
        roll = values if _right_wing_down(long_name) else -values
    clean = [np.where(np.isfinite(a), a, 0.0) for a in (heading, pitch, roll)]
    return clean[0], clean[1], clean[2]


def wing_outline(
    position: NDArray, heading: NDArray, pitch: NDArray, roll: NDArray, size: float
) -> NDArray[np.float64]:
    """The outline :data:`OUTLINE` of each agent in ``{I}``: ``(..., 5, 3)`` points.

    ``position`` is ``(..., 3)``, the angles ``(...)`` in the view's convention, ``size`` the
    distance from the centre to the nose (m).
    """
    psi, theta, phi = (np.asarray(a, dtype=float)[..., None] for a in (heading, pitch, roll))
    forward = np.stack([np.cos(psi) * np.cos(theta), np.sin(psi) * np.cos(theta),
                        np.sin(theta) * np.ones_like(psi)], axis=-1)
    left_level = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)
    up = np.cross(forward, left_level)
    left = np.cos(phi)[..., None] * left_level + np.sin(phi)[..., None] * up
    body = OUTLINE * size
    return (np.asarray(position, dtype=float)[..., None, :]
            + body[:, 0, None] * forward + body[:, 1, None] * left)
