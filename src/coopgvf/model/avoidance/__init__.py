"""Collision avoidance: a safety filter on the guidance (control barrier functions).

The guiding field's velocity command of each agent is changed as little as possible so that
every pair of agents and every obstacle keeps a barrier function non-negative (Wang, Ames and
Egerstedt, "Safety barrier certificates for collisions-free multirobot systems", IEEE T-RO
2017): :mod:`~coopgvf.model.avoidance.config` holds the settings (:class:`Avoidance`,
:class:`Obstacle`), :mod:`~coopgvf.model.avoidance.grid` the neighbour search (a uniform
grid), :mod:`~coopgvf.model.avoidance.qp` the exact solution of each agent's small quadratic
program, :mod:`~coopgvf.model.avoidance.barriers` the filter of a whole swarm and
:mod:`~coopgvf.model.avoidance.onboard` that of one agent on board (the controller's). The compiled
core has the same in C (``_avoid.h``); docs/avoidance.md states the method and its limits.
"""

from coopgvf.model.avoidance.barriers import FilterResult, filter_points, obstacle_motion
from coopgvf.model.avoidance.config import SENSING_FACTOR, Avoidance, Obstacle
from coopgvf.model.avoidance.grid import neighbour_pairs
from coopgvf.model.avoidance.qp import solve_qp

__all__ = [
    "SENSING_FACTOR",
    "Avoidance",
    "FilterResult",
    "Obstacle",
    "filter_points",
    "neighbour_pairs",
    "obstacle_motion",
    "solve_qp",
]
