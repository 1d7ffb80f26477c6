"""The schedules' records: an agent dropping out (and rejoining), a switch of topology."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopgvf.errors import CoopGVFError

__all__ = ["Dropout", "TopologySwitch"]


@dataclass(frozen=True)
class Dropout:
    """Agent ``agent`` (numbered from 1) is inactive from ``leave`` until ``rejoin`` (s).

    ``rejoin=None``: it never comes back. While inactive an agent neither moves (its position
    and theta are frozen) nor broadcasts, and messages sent to it are discarded.
    """

    agent: int
    leave: float
    rejoin: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.agent, bool) or not isinstance(self.agent, int | np.integer):
            raise CoopGVFError(f"dropout agent must be an agent number, got {self.agent!r}")
        leave = float(self.leave)
        if not np.isfinite(leave) or leave < 0:
            raise CoopGVFError(f"dropout leave time must be finite and >= 0 s, got {self.leave!r}")
        if self.rejoin is not None:
            rejoin = float(self.rejoin)
            if not np.isfinite(rejoin) or rejoin <= leave:
                raise CoopGVFError(
                    f"dropout of agent {self.agent}: rejoin = {self.rejoin!r} s must be after "
                    f"leave = {leave:g} s"
                )
            object.__setattr__(self, "rejoin", rejoin)
        object.__setattr__(self, "agent", int(self.agent))
        object.__setattr__(self, "leave", leave)


@dataclass(frozen=True)
class TopologySwitch:
    """From ``time`` (s) on, only ``edges`` (pairs of agents, either orientation) are active.

    The edges must be edges of the system's :class:`~coopgvf.model.formation.Formation`, which
    gives their offsets and weights. Before the first switch every edge is active.
    """

    time: float
    edges: tuple[tuple[int, int], ...]

    def __post_init__(self) -> None:
        t = float(self.time)
        if not np.isfinite(t) or t < 0:
            raise CoopGVFError(f"topology switch time must be finite and >= 0 s, got {self.time!r}")
        edges = []
        for e in self.edges:
            if len(e) != 2:
                raise CoopGVFError(f"a topology edge must name two agents, got {e!r}")
            edges.append((int(e[0]), int(e[1])))
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "edges", tuple(edges))
