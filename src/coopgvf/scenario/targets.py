"""The ``[target]`` section: one model per kind of target kinematics, discriminated on
``kind``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, ClassVar, Literal

from pydantic import Field

from coopgvf.errors import ScenarioError
from coopgvf.scenario.base import Variant, check_length
from coopgvf.scenario.values import Number, Scalars, TimeValue, Vector

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.model.targets import AbstractKinematics


class StaticTarget(Variant):
    """At rest; ``attitude`` is a heading in 2-D and ``[roll, pitch, yaw]`` in 3-D."""

    kind: Literal["static"]
    position: Vector
    attitude: Scalars | None = None
    vectors: ClassVar = ("position",)

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        if dim == 2 and isinstance(self.attitude, list):
            raise ScenarioError(f"{section}.attitude: must be one heading (a number) in 2-D")
        if dim == 3 and self.attitude is not None:
            if not isinstance(self.attitude, list):
                raise ScenarioError(f"{section}.attitude: must be [roll, pitch, yaw] in 3-D")
            check_length(self.attitude, 3, f"{section}.attitude", dim)

    def build(self) -> AbstractKinematics:
        from coopgvf.model.targets import Static

        return Static(self.position, self.attitude)


class UnicycleTarget(Variant):
    kind: Literal["unicycle"]
    position: Vector
    heading: Number = 0.0
    speed: TimeValue
    turn_rate: TimeValue = 0.0
    dims: ClassVar = (2,)
    vectors: ClassVar = ("position",)

    def build(self) -> AbstractKinematics:
        from coopgvf.model.targets import Unicycle

        return Unicycle(self.position, self.heading, self.speed, self.turn_rate)


class AircraftTarget(Variant):
    kind: Literal["aircraft"]
    position: Vector
    attitude: Vector = [0.0, 0.0, 0.0]  # noqa: RUF012  (pydantic copies it)
    body_velocity: list[TimeValue]
    body_rates: list[TimeValue] = [0.0, 0.0, 0.0]  # noqa: RUF012  (pydantic copies it)
    dims: ClassVar = (3,)
    vectors: ClassVar = ("position", "attitude", "body_velocity", "body_rates")

    def build(self) -> AbstractKinematics:
        from coopgvf.model.targets import Aircraft

        return Aircraft(self.position, self.attitude, self.body_velocity, self.body_rates)


class PrescribedTarget(Variant):
    """``state``: formulas in ``t`` for ``(x_d, y_d, psi)`` or ``(x_d, y_d, z_d, roll, ...)``."""

    kind: Literal["prescribed"]
    state: list[TimeValue]

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        check_length(self.state, 3 if dim == 2 else 6, f"{section}.state", dim)

    def build(self) -> AbstractKinematics:
        from coopgvf.model.targets import Prescribed

        return Prescribed([str(s) if isinstance(s, str) else s for s in self.state])


TargetSpec = Annotated[
    StaticTarget | UnicycleTarget | AircraftTarget | PrescribedTarget,
    Field(discriminator="kind"),
]
