"""What every section of a scenario shares: key paths in messages and the model bases.

:func:`key_path` and :func:`show_value` write key paths and values in messages; :func:`in_section`
re-raises the library's errors as :class:`~coopgvf.errors.ScenarioError` naming a section;
:class:`Model` forbids unknown keys and :class:`Variant` is the base of the variants of a
section told apart by ``kind`` (``[path]``, ``[target]``), checked against ``dimension``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict

from coopgvf.errors import CoopGVFError, ScenarioError


def key_path(*parts: str | int) -> str:
    """A key path as written in messages and overrides, 0-based list indices.

    Examples
    --------
    >>> key_path("agents", 1, "position")
    'agents.1.position (agent 2)'
    >>> key_path("field", "k")
    'field.k'
    """
    text = ".".join(str(p) for p in parts)
    if len(parts) >= 2 and isinstance(parts[1], int) and parts[0] in ("agents", "edges"):
        text += f" ({parts[0][:-1]} {parts[1] + 1})"
    return text


def show_value(value: Any) -> str:
    """A value for a message: numbers compactly, other values by repr, shortened."""
    text = repr(value)
    return text if len(text) <= 80 else text[:60] + "..." + text[-10:]


@contextlib.contextmanager
def in_section(key: str) -> Iterator[None]:
    """Re-raise the library's errors while building ``key`` as ScenarioError naming it."""
    try:
        yield
    except ScenarioError:
        raise
    except CoopGVFError as err:
        raise ScenarioError(f"{key}: {err}") from err


def check_length(vector: list | None, n: int, key: str, dim: int) -> None:
    if vector is not None and len(vector) != n:
        raise ScenarioError(
            f"{key}: must have {n} entries in a {dim}-D scenario, got {len(vector)}"
        )


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)


class Variant(Model):
    """A variant of a section, told apart by ``kind``; ``dims`` are the dimensions it allows."""

    dims: ClassVar[tuple[int, ...]] = (2, 3)
    #: Fields that are vectors of ``dimension`` entries.
    vectors: ClassVar[tuple[str, ...]] = ()

    def check(self, dim: int, section: str) -> None:
        kind = getattr(self, "kind", "")
        if dim not in self.dims:
            raise ScenarioError(
                f"{section}: kind {kind!r} is {self.dims[0]}-D only, but the scenario is "
                f"{dim}-D (dimension = {dim})"
            )
        for name in self.vectors:
            check_length(getattr(self, name), dim, f"{section}.{name}", dim)
