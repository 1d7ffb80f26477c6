"""``[avoidance]``: the safety filter that keeps agents apart and out of obstacles."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from coopgvf.scenario.base import Model, check_length
from coopgvf.scenario.values import PositiveNumber, Vector


class ObstacleSpec(Model):
    """One ``[[avoidance.obstacles]]``: a circle (2-D) or sphere (3-D) the agents keep out of."""

    center: Vector = Field(
        description="m. The centre: in {I} (frame = \"inertial\") or in the target's frame {P} "
        "(frame = \"moving\").")
    radius: PositiveNumber = Field(
        description="m. The agents keep separation / 2 from its surface.")
    frame: Literal["inertial", "moving"] = Field(
        "inertial", description="`inertial`: fixed in {I}; `moving`: fixed in {P}, so that it "
        "moves with the target.")


class AvoidanceSpec(Model):
    """The safety filter (docs/avoidance.md): each agent's command is the one closest to the
    field's that keeps ``dh/dt >= -gamma h`` for every pair and obstacle barrier ``h``.

    Examples
    --------
    >>> spec = AvoidanceSpec(separation=0.5, gamma=2.0)
    >>> spec.build(2).sensing_radius
    1.5
    """

    separation: PositiveNumber = Field(
        description="m. The least distance between any two agents.")
    gamma: PositiveNumber = Field(
        2.0, description="1/s. The barrier's class-K gain: dh/dt >= -gamma h (larger lets "
        "agents approach the separation faster).")
    sensing_radius: PositiveNumber | None = Field(
        None, description="m. Neighbours farther away are ignored; larger than separation "
        "(3 separations when not given).")
    lookahead: PositiveNumber | None = Field(
        None, description="m. Unicycles: the distance ahead of the vehicle of the point the "
        "filter steers (separation / 4 when not given).")
    obstacles: list[ObstacleSpec] = Field(
        [], description="`[[avoidance.obstacles]]` tables: circles (2-D) or spheres (3-D) the "
        "agents keep out of.")

    def check(self, dim: int) -> None:
        for k, o in enumerate(self.obstacles):
            check_length(o.center, dim, f"avoidance.obstacles.{k}.center", dim)

    def build(self, dim: int):
        """The :class:`coopgvf.model.avoidance.Avoidance` of this section."""
        from coopgvf.model.avoidance import Avoidance, Obstacle

        self.check(dim)
        return Avoidance(
            self.separation, self.gamma, sensing_radius=self.sensing_radius,
            lookahead=self.lookahead,
            obstacles=[Obstacle(tuple(o.center), o.radius, o.frame) for o in self.obstacles])
