"""The ``[path]`` section: one model per path kind, discriminated on ``kind``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, ClassVar, Literal

from pydantic import Field, StringConstraints

from coopgvf.errors import ScenarioError
from coopgvf.scenario.base import Variant, check_length
from coopgvf.scenario.values import Number, PositiveNumber, ThetaFormula, Vector

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.model.paths.base import AbstractPath


#: A unit's name: a short word of letters, digits and ``/ . ^ - %`` (e.g. ``"s"``, ``"rad"``).
UnitName = Annotated[str, StringConstraints(pattern=r"^[A-Za-z%][A-Za-z0-9%/.^-]{0,15}$")]


class _PathVariant(Variant):
    """What every path kind has: ``theta_unit``, the unit of ``theta`` in the tables, files and
    figures (by default the path's own: ``rad`` for the closed forms and formulas, ``m`` for
    splines; a scenario whose ``theta`` means something else says so, e.g. ``"s"`` when
    ``theta`` is the time of the ideal motion)."""

    theta_unit: Annotated[UnitName | None, Field(description=(
        "The unit of `theta` in the tables, `summary.json`, `results.nc` and the figures; by "
        "default the path's own (`rad` for the closed forms and formulas, `m` for splines); "
        "e.g. `\"s\"` when `theta` is the time of the ideal motion (the escorts)."))] = None

    def build(self, dim: int) -> AbstractPath:  # pragma: no cover - every kind has its own
        raise NotImplementedError

    def make(self, dim: int) -> AbstractPath:
        """The path of this section, with ``theta_unit`` if the scenario gives one."""
        path = self.build(dim)
        if self.theta_unit is not None:
            path.theta_unit = self.theta_unit
        return path


class LinePath(_PathVariant):
    """``point + theta * direction`` (open)."""

    kind: Literal["line"]
    point: Vector
    direction: Vector
    vectors: ClassVar = ("point", "direction")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Line

        return Line(self.point, self.direction)


class CirclePath(_PathVariant):
    kind: Literal["circle"]
    radius: PositiveNumber
    center: Vector = [0.0, 0.0]  # noqa: RUF012  (pydantic copies it)
    dims: ClassVar = (2,)
    vectors: ClassVar = ("center",)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Circle

        return Circle(self.radius, self.center)


class EllipsePath(_PathVariant):
    kind: Literal["ellipse"]
    a: PositiveNumber
    b: PositiveNumber
    center: Vector = [0.0, 0.0]  # noqa: RUF012  (pydantic copies it)
    dims: ClassVar = (2,)
    vectors: ClassVar = ("center",)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Ellipse

        return Ellipse(self.a, self.b, self.center)


class LissajousPath(_PathVariant):
    kind: Literal["lissajous"]
    amplitude: Vector
    frequency: Vector
    phase: Vector | None = None
    offset: Vector | None = None
    vectors: ClassVar = ("amplitude", "frequency", "phase", "offset")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Lissajous

        return Lissajous(self.amplitude, self.frequency, self.phase, self.offset)


class TrefoilPath(_PathVariant):
    kind: Literal["trefoil"]
    scale: PositiveNumber = 1.0

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Trefoil

        return Trefoil(self.scale, dim)


class LemniscatePath(_PathVariant):
    kind: Literal["lemniscate", "figure-eight"]
    a: PositiveNumber = 1.0
    b: PositiveNumber = 1.0
    dims: ClassVar = (2,)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Lemniscate

        return Lemniscate(self.a, self.b)


class HelixPath(_PathVariant):
    kind: Literal["helix"]
    radius: PositiveNumber = 1.0
    pitch: Number = 1.0
    dims: ClassVar = (3,)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import Helix

        return Helix(self.radius, self.pitch)


class ExpressionPathSpec(_PathVariant):
    """Components as formulas in ``theta``; ``z`` is required exactly in 3-D."""

    kind: Literal["expression"]
    x: ThetaFormula
    y: ThetaFormula
    z: ThetaFormula | None = None
    period: PositiveNumber | None = None

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        if dim == 3 and self.z is None:
            raise ScenarioError(f"{section}: missing required key 'z' in a 3-D scenario")
        if dim == 2 and self.z is not None:
            raise ScenarioError(f"{section}.z: a 2-D scenario has no z component; remove it")

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import ExpressionPath

        parts = [self.x, self.y] + ([self.z] if dim == 3 else [])
        return ExpressionPath(*(str(p) for p in parts), period=self.period)


class SplinePathSpec(_PathVariant):
    kind: Literal["spline"]
    waypoints: list[Vector]
    closed: Annotated[bool, Field(strict=True)] = False

    def check(self, dim: int, section: str) -> None:
        super().check(dim, section)
        for k, point in enumerate(self.waypoints):
            check_length(point, dim, f"{section}.waypoints.{k}", dim)

    def build(self, dim: int) -> AbstractPath:
        from coopgvf.model.paths import SplinePath

        return SplinePath(self.waypoints, closed=self.closed)


PathSpec = Annotated[
    LinePath
    | CirclePath
    | EllipsePath
    | LissajousPath
    | TrefoilPath
    | LemniscatePath
    | HelixPath
    | ExpressionPathSpec
    | SplinePathSpec,
    Field(discriminator="kind"),
]
