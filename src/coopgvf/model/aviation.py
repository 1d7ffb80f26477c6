"""Aviation's angle conventions, and the one conversion between them and ``{I}``'s.

The field's mathematics works in ``{I}``, east-north-up: a heading or course is the angle of a
direction from x (east), counter-clockwise, and a turn is positive counter-clockwise (so the
fixed-wing's roll command is positive into such a turn, left wing down). Aviation users read
the flight outputs of aircraft (results.nc, the flight figures, the tables) in their own:

- **roll** positive right wing down (ArduPilot's, PX4's and JSBSim's ``phi``);
- **pitch** positive nose up (the same in both);
- **heading** (of the nose) and **course** (of the ground velocity) from north, clockwise, in
  ``[0, 2 pi)``; a **turn rate** positive clockwise seen from above (a right turn).

Each converted variable says its convention in its ``convention`` attribute (one of the
constants below); a reader turns it back into ``{I}`` with :func:`enu_yaw` and
:func:`roll_right_wing_down`, which also read the variables coopgvf wrote before (no
``convention`` attribute: the ``{I}`` convention, a roll positive left wing down).
docs/conventions.md says which output uses which.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CLOCKWISE_TURN",
    "ENU_ANGLE",
    "ENU_TURN",
    "FROM_NORTH_CLOCKWISE",
    "NOSE_UP",
    "RIGHT_WING_DOWN",
    "enu_yaw",
    "from_north_clockwise",
    "roll_right_wing_down",
]

#: ``convention`` of a roll positive right wing down.
RIGHT_WING_DOWN = "aviation: roll positive right wing down"
#: ``convention`` of a pitch positive nose up.
NOSE_UP = "aviation: pitch positive nose up"
#: ``convention`` of a heading or course from north, clockwise, in [0, 2 pi).
FROM_NORTH_CLOCKWISE = "aviation: from north, clockwise, in [0, 2 pi)"
#: ``convention`` of a turn rate positive clockwise seen from above (a right turn).
CLOCKWISE_TURN = "aviation: positive clockwise seen from above (a right turn)"
#: ``convention`` of an angle in {I}: from x (east), counter-clockwise.
ENU_ANGLE = "ENU {I}: from x (east), counter-clockwise"
#: ``convention`` of a turn rate in {I}: positive counter-clockwise seen from above.
ENU_TURN = "ENU {I}: positive counter-clockwise seen from above (a left turn)"


def from_north_clockwise(angle: ArrayLike) -> NDArray[np.float64]:
    """An angle of ``{I}`` (from east, counter-clockwise) as a heading from north, clockwise,
    in ``[0, 2 pi)``; NaN stays NaN.

    Examples
    --------
    >>> np.degrees(from_north_clockwise([math.pi / 2, 0.0, -math.pi / 2, math.pi])).tolist()
    [0.0, 90.0, 180.0, 270.0]
    """
    out = np.mod(math.pi / 2 - np.asarray(angle, dtype=float), 2 * math.pi)
    return np.where(out >= 2 * math.pi, 0.0, out)  # mod of a tiny negative gives 2 pi


def enu_yaw(values: ArrayLike, attrs: Mapping | None = None) -> NDArray[np.float64]:
    """A heading series as an angle of ``{I}`` (from east, counter-clockwise).

    ``attrs`` are the variable's attributes: with ``convention`` :data:`FROM_NORTH_CLOCKWISE`
    the values are converted, otherwise (``{I}``'s own, or no attribute) returned as they are.

    Examples
    --------
    >>> enu_yaw([0.0, math.pi / 2], {"convention": FROM_NORTH_CLOCKWISE}).tolist() == [
    ...     math.pi / 2, 0.0]
    True
    >>> enu_yaw([0.3]).tolist()
    [0.3]
    """
    v = np.asarray(values, dtype=float)
    if (attrs or {}).get("convention") == FROM_NORTH_CLOCKWISE:
        return math.pi / 2 - v
    return v


def roll_right_wing_down(values: ArrayLike, attrs: Mapping | None = None) -> NDArray[np.float64]:
    """A roll series as a roll positive right wing down.

    With ``convention`` :data:`RIGHT_WING_DOWN` the values are that already; without it they
    are a roll of ``{I}``'s convention, positive into a counter-clockwise turn (left wing
    down), as coopgvf wrote it before, and are negated.

    Examples
    --------
    >>> roll_right_wing_down([0.2], {"convention": RIGHT_WING_DOWN}).tolist()
    [0.2]
    >>> roll_right_wing_down([0.2]).tolist()
    [-0.2]
    """
    v = np.asarray(values, dtype=float)
    if (attrs or {}).get("convention") == RIGHT_WING_DOWN:
        return v
    return -v
