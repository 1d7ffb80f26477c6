"""A validated sweep and the runs it defines: :class:`Sweep`, and a :class:`Point` per run."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from typing import Any, NamedTuple

from coopgvf.studies.sweep.spec import SweepSpec


class Point(NamedTuple):
    """One run of a sweep: its flat ``index``, the swept ``values`` (in parameter order)
    and every override it is loaded with."""

    index: int
    values: tuple[Any, ...]
    overrides: tuple[str, ...]


def toml_value(value: Any) -> str:
    """``value`` as TOML text, so that ``KEY=<text>`` reads it back exactly.

    Examples
    --------
    >>> toml_value(0.1), toml_value(3), toml_value("0.2*sin(t)"), toml_value(True)
    ('0.1', '3', '"0.2*sin(t)"', 'true')
    """
    import tomli_w

    return tomli_w.dumps({"v": value}).strip()[len("v = ") :]


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A validated sweep: the file, its resolved base scenario and the runs it defines.

    Use :func:`load_sweep` or :func:`load_sweep_text` to make one.
    """

    spec: SweepSpec
    text: str
    source: str
    base_source: str
    base_text: str

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def dims(self) -> tuple[str, ...]:
        """The parameter keys (the dataset's dimensions in mode ``grid``)."""
        return tuple(p.key for p in self.spec.parameters)

    @property
    def values(self) -> tuple[list[Any], ...]:
        """The values of every parameter, in order."""
        return tuple(p.expand() for p in self.spec.parameters)

    @property
    def shape(self) -> tuple[int, ...]:
        """``(n_1, ..., n_p)`` in mode ``grid``; ``(n_runs,)`` in mode ``zip``."""
        lengths = tuple(len(v) for v in self.values)
        return lengths if self.spec.mode == "grid" else (lengths[0],)

    @property
    def n_runs(self) -> int:
        return math.prod(self.shape)

    def points(self) -> list[Point]:
        """Every run, by flat index (C order over the parameters in mode ``grid``)."""
        values = self.values
        combos: Iterator[tuple[Any, ...]]
        if self.spec.mode == "grid":
            combos = itertools.product(*values)
        else:
            combos = zip(*values, strict=True)
        fixed, dims = tuple(self.spec.overrides), self.dims
        return [
            Point(i, tuple(combo),
                  fixed + tuple(f"{k}={toml_value(v)}" for k, v in zip(dims, combo, strict=True)))
            for i, combo in enumerate(combos)
        ]

    def definition(self) -> dict[str, Any]:
        """Everything that determines the runs' results (what :attr:`digest` hashes)."""
        c = self.spec.collect
        out = {
            "base_text": self.base_text,
            "mode": self.spec.mode,
            "parameters": [[k, v] for k, v in zip(self.dims, self.values, strict=True)],
            "overrides": list(self.spec.overrides),
            "collect": {"times": [float(t) for t in c.times],
                        "thresholds": [float(t) for t in c.thresholds],
                        "summary": list(c.summary)},
        }
        if self.spec.time_limit is not None:  # absent otherwise: earlier sweeps keep their digest
            out["time_limit"] = float(self.spec.time_limit)
        return out

    @property
    def digest(self) -> str:
        """SHA-256 of :meth:`definition`: a resumed sweep must have the same."""
        text = json.dumps(self.definition(), sort_keys=True, allow_nan=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def collect(self) -> dict[str, Any]:
        """``collect`` as the plain dict :func:`run_point` takes."""
        return self.definition()["collect"]
