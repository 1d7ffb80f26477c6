"""The optional ``[transform]`` section: the target's rigid frame (``kind = "rigid"``, the
default when ``kind`` is left out) or a transformation given by formulas."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Discriminator, Tag

from coopgvf.scenario.base import Model
from coopgvf.scenario.values import FormulaText, PositiveNumber

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.model.targets import AbstractKinematics
    from coopgvf.model.transforms import AbstractTransform


class RigidTransform(Model):
    """The target's rigid frame (the default)."""

    kind: Literal["rigid"] = "rigid"

    def build(self, kinematics: AbstractKinematics) -> AbstractTransform | None:
        return None  # CooperativeSystem takes the kinematics' own rigid transform


class ExpressionTransformSpec(Model):
    """``components``: formulas in ``x, y[, z]``, ``t`` and the target's state names."""

    kind: Literal["expression"]
    components: list[FormulaText]
    max_condition: PositiveNumber | None = None

    def build(self, kinematics: AbstractKinematics) -> AbstractTransform | None:
        from coopgvf.model.transforms import ExpressionTransform

        options = {} if self.max_condition is None else {"max_condition": self.max_condition}
        return ExpressionTransform(
            [str(c) for c in self.components], zeta_names=kinematics.state_names, **options
        )


def _transform_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        return value.get("kind", "rigid")
    return getattr(value, "kind", None)


TransformSpec = Annotated[
    Annotated[RigidTransform, Tag("rigid")] | Annotated[ExpressionTransformSpec, Tag("expression")],
    Discriminator(_transform_kind),
]
