"""The error of the field portraits and the checks of their arguments."""

from __future__ import annotations

import numpy as np

from coopgvf.errors import CoopGVFError
from coopgvf.model.field import GuidingField
from coopgvf.model.paths import AbstractPath

__all__ = [
    "PortraitError",
    "check_extent",
    "check_field",
    "check_finite",
    "check_point",
    "check_positive",
]


class PortraitError(CoopGVFError):
    """A field portrait was asked for with an unknown source, a bad value or a bad file name."""


def check_finite(value, name: str) -> float:
    """``value`` as a finite float, or a :class:`PortraitError` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PortraitError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise PortraitError(f"{name} must be finite, got {value!r}")
    return v


def check_positive(value, name: str) -> float:
    """``value`` as a finite float > 0, or a :class:`PortraitError` naming ``name``."""
    v = check_finite(value, name)
    if v <= 0:
        raise PortraitError(f"{name} must be > 0, got {value!r}")
    return v


def check_point(value, name: str) -> tuple[float, float]:
    """``value`` as two finite floats ``(x, y)``, or a :class:`PortraitError`."""
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise PortraitError(f"{name} must be two finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1])


def check_extent(value) -> tuple[float, float, float, float]:
    """``value`` as ``(xmin, xmax, ymin, ymax)`` with ``xmin < xmax``, ``ymin < ymax``."""
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape != (4,) or not np.all(np.isfinite(arr)) or arr[0] >= arr[1] or arr[2] >= arr[3]:
        raise PortraitError(
            f"extent must be (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax, "
            f"got {value!r}"
        )
    return float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3])


def check_field(path: AbstractPath, field: GuidingField) -> None:
    """Refuse a ``path`` and ``field`` that are not both 2-D or both 3-D library objects."""
    if not isinstance(field, GuidingField):
        raise PortraitError(f"field must be a GuidingField, got {type(field).__name__}")
    if not isinstance(path, AbstractPath):
        raise PortraitError(f"path must be an AbstractPath, got {type(path).__name__}")
    if path.dim != field.dim or path.dim not in (2, 3):
        raise PortraitError(
            f"path and field must both be 2-D or both 3-D, got a {path.dim}-D path and a "
            f"{field.dim}-D field"
        )
