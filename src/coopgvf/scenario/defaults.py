"""Defaults that are probably a mistake when left out: one warning line each.

A scenario may leave out a value whose default makes a part of it do nothing; that is legal
(earlier scenarios rely on it) but rarely meant, so it is warned about in one
``coopgvf: warning:`` line, and writing the default out explicitly silences the warning:

- ``field.k_c`` left out while ``[[edges]]`` or ``[ring]`` link the agents: ``k_c = 0``, so
  the graph is there but the agents do not coordinate;
- ``delta`` left out on an edge between two agents: ``delta = 0``, so the two agents are driven
  to the same point of the path.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.scenario.scenario import Scenario

__all__ = ["warn_silent_defaults"]

_SHOWN = 4  # edges named in the warning; the rest are counted


def warn_silent_defaults(scenario: Scenario) -> None:
    """Warn (:class:`UserWarning`) about each default of the list above that ``scenario``
    leaves out."""
    linked = bool(scenario.edges) or scenario.ring is not None
    if linked and "k_c" not in scenario.field.model_fields_set:
        graph = "[ring]" if scenario.ring is not None else f"{len(scenario.edges)} [[edges]]"
        warnings.warn(
            f"field.k_c is not set, so the agents do not coordinate (k_c = 0) although "
            f"{graph} link them; set field.k_c (e.g. 1), or k_c = 0 to say so",
            UserWarning, stacklevel=2)
    missing = [k for k, e in enumerate(scenario.edges) if "delta" not in e.model_fields_set]
    if missing:
        names = ", ".join(f"edges.{k} ({'-'.join(map(str, scenario.edges[k].between))})"
                          for k in missing[:_SHOWN])
        more = f" and {len(missing) - _SHOWN} more" if len(missing) > _SHOWN else ""
        warnings.warn(
            f"{names}{more}: delta is not set, so the two agents are driven to the same point "
            "of the path (delta = 0); set delta, or delta = 0 to say so",
            UserWarning, stacklevel=2)
