"""The sweep file: its pydantic models, strictly validated, and their error messages.

The format is documented in the docstring of :mod:`coopgvf.studies.sweep`;
:func:`validation_message`
turns a :class:`pydantic.ValidationError` into the one-line message a :class:`SweepError` shows.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

#: Most runs one sweep may define.
MAX_RUNS = 100_000
#: Scalar fields of ``SimulationResult.summary()`` that ``collect.summary`` may name.
SUMMARY_FIELDS = (
    "t_final",
    "max_final_path_error",
    "max_final_coordination_error",
    "path_error_below_1e-3_after",
    "min_field_norm",
    "wall_time_s",
    "rhs_evaluations",
)
#: Names the dataset uses itself (a parameter key may not be one of them).
_RESERVED = (
    "run", "time", "threshold", "status", "message", "wall_time", "coordination_error",
    "path_error", "coordination_settle_time", "path_settle_time", *SUMMARY_FIELDS,
)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


Scalar = StrictBool | StrictInt | StrictFloat | StrictStr
Count = Annotated[int, Field(strict=True, ge=1, le=MAX_RUNS)]
Real = StrictInt | StrictFloat


def _finite(*pairs: tuple[str, float]) -> None:
    """Refuse non-finite numbers and integers beyond the float range (the scenario's check)."""
    from coopgvf.scenario.values import finite_float

    for name, value in pairs:
        try:
            finite_float(value)
        except ValueError as err:
            raise ValueError(f"{name} {err}") from None


def _finite_inside(name: str, value: Any) -> None:
    """:func:`_finite` for every number in an override's value (lists and tables too): no
    scenario key takes a non-finite number, so the sweep refuses it before any run."""
    if isinstance(value, list):
        for item in value:
            _finite_inside(name, item)
    elif isinstance(value, dict):
        for item in value.values():
            _finite_inside(name, item)
    elif isinstance(value, int | float) and not isinstance(value, bool):
        _finite((name, value))


class RangeSpec(_Model):
    """``num`` values from ``start`` to ``stop`` (both included), evenly or log-spaced."""

    start: Real
    stop: Real
    num: Count
    spacing: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _check(self) -> RangeSpec:
        _finite(("start", self.start), ("stop", self.stop))
        if self.spacing == "log" and (self.start <= 0 or self.stop <= 0):
            raise ValueError(
                f"spacing 'log' needs start > 0 and stop > 0, got start = {self.start!r}, "
                f"stop = {self.stop!r}"
            )
        return self

    def expand(self) -> list[float]:
        make = np.geomspace if self.spacing == "log" else np.linspace
        return [float(v) for v in make(float(self.start), float(self.stop), self.num)]


class RandomSpec(_Model):
    """``num`` seeded draws in ``[low, high)``, uniform or log-uniform, in draw order."""

    low: Real
    high: Real
    num: Count
    seed: Annotated[int, Field(strict=True, ge=0)]
    distribution: Literal["uniform", "loguniform"] = "uniform"

    @model_validator(mode="after")
    def _check(self) -> RandomSpec:
        _finite(("low", self.low), ("high", self.high))
        if not self.low < self.high:
            raise ValueError(f"low must be < high, got low = {self.low!r}, high = {self.high!r}")
        if self.distribution == "loguniform" and self.low <= 0:
            raise ValueError(f"distribution 'loguniform' needs low > 0, got {self.low!r}")
        return self

    def expand(self) -> list[float]:
        rng = np.random.default_rng(self.seed)
        if self.distribution == "loguniform":
            draws = np.exp(rng.uniform(np.log(self.low), np.log(self.high), self.num))
        else:
            draws = rng.uniform(self.low, self.high, self.num)
        return [float(v) for v in draws]


class ParameterSpec(_Model):
    """One swept value: an override ``key`` and exactly one of ``values``, ``range``,
    ``random``."""

    key: StrictStr
    values: Annotated[list[Scalar], Field(min_length=1, max_length=MAX_RUNS)] | None = None
    range: RangeSpec | None = None
    random: RandomSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> ParameterSpec:
        from coopgvf.scenario import parse_override

        for k, value in enumerate(self.values or ()):
            if isinstance(value, int | float) and not isinstance(value, bool):
                _finite((f"values.{k}", value))
        given = [n for n in ("values", "range", "random") if getattr(self, n) is not None]
        if len(given) != 1:
            which = " and ".join(given) if given else "none"
            raise ValueError(f"give exactly one of values, range, random (got {which})")
        parse_override(f"{self.key}=0")  # a ScenarioError (a ValueError) names the problem
        if self.key in _RESERVED:
            raise ValueError(f"key {self.key!r} is a name the dataset uses itself")
        return self

    def expand(self) -> list[Any]:
        """The values this parameter takes, in order."""
        if self.values is not None:
            return list(self.values)
        return (self.range or self.random).expand()  # type: ignore[union-attr]


class CollectSpec(_Model):
    """What every run records besides its status (see the module docstring)."""

    times: Annotated[list[Real], Field(max_length=1000)] = []
    thresholds: Annotated[list[Real], Field(max_length=100)] = [1e-3]
    summary: list[Literal[SUMMARY_FIELDS]] = [  # type: ignore[valid-type]
        "max_final_path_error",
        "max_final_coordination_error",
        "min_field_norm",
        "rhs_evaluations",
    ]

    @model_validator(mode="after")
    def _check(self) -> CollectSpec:
        for name in ("times", "thresholds", "summary"):
            items = getattr(self, name)
            if len(set(items)) != len(items):
                raise ValueError(f"{name}: entries must be distinct, got {items!r}")
        _finite(*((f"times.{k}", t) for k, t in enumerate(self.times)),
                *((f"thresholds.{k}", t) for k, t in enumerate(self.thresholds)))
        if any(not math.isfinite(t) or t < 0 for t in self.times):
            raise ValueError(f"times must be finite and >= 0, got {self.times!r}")
        if any(not math.isfinite(t) or t <= 0 for t in self.thresholds):
            raise ValueError(f"thresholds must be finite and > 0, got {self.thresholds!r}")
        return self


class SweepSpec(_Model):
    """A whole sweep file, validated (see the module docstring)."""

    name: Annotated[str, Field(strict=True, min_length=1)]
    description: StrictStr = ""
    base: Annotated[str, Field(strict=True, min_length=1)]
    mode: Literal["grid", "zip"] = "grid"
    parameters: Annotated[list[ParameterSpec], Field(min_length=1)]
    overrides: list[StrictStr] = []
    collect: CollectSpec = CollectSpec()
    time_limit: Annotated[Real, Field(gt=0, allow_inf_nan=False)] | None = None

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        from coopgvf.scenario import parse_override

        if self.time_limit is not None:
            _finite(("time_limit", self.time_limit))

        keys = [p.key for p in self.parameters]
        repeated = sorted({k for k in keys if keys.count(k) > 1})
        if repeated:
            raise ValueError(f"parameters: key {repeated[0]!r} is swept more than once")
        for k, text in enumerate(self.overrides):
            _finite_inside(f"overrides.{k}", parse_override(text)[1])
        fixed = {".".join(parse_override(o)[0]) for o in self.overrides}
        clash = [k for k in keys if k in fixed]
        if clash:
            raise ValueError(
                f"overrides: {clash[0]!r} is also a swept parameter; remove one of the two"
            )
        lengths = [len(p.expand()) for p in self.parameters]
        if self.mode == "zip" and len(set(lengths)) > 1:
            counts = ", ".join(f"{k}: {n}" for k, n in zip(keys, lengths, strict=True))
            raise ValueError(
                "mode 'zip' pairs the i-th values of every parameter, so they need as many "
                f"values each; got {counts}"
            )
        total = lengths[0] if self.mode == "zip" else math.prod(lengths)
        if total > MAX_RUNS:
            raise ValueError(f"the sweep has {total} runs, more than {MAX_RUNS}")
        if self.mode == "grid":
            for p in self.parameters:
                values = p.expand()
                labels = [json.dumps(v) for v in values]
                if len(set(labels)) != len(labels):
                    raise ValueError(
                        f"parameters: {p.key!r} repeats a value; in mode 'grid' each "
                        "parameter's values must be distinct"
                    )
        return self


# ----------------------------------------------------------------------------- messages


_MODELS = {
    (): SweepSpec,
    ("parameters",): ParameterSpec,
    ("parameters", "range"): RangeSpec,
    ("parameters", "random"): RandomSpec,
    ("collect",): CollectSpec,
}


def _describe(error: Mapping[str, Any]) -> str:
    loc = tuple(error["loc"])
    where = ".".join(str(p) for p in loc[:-1]) or "the sweep file"
    if error["type"] in ("extra_forbidden", "missing"):
        model = _MODELS.get(tuple(p for p in loc[:-1] if isinstance(p, str)))
        if error["type"] == "missing":
            return f"missing required key {loc[-1]!r} in {where}"
        fields = list(model.model_fields) if model is not None else []
        close = difflib.get_close_matches(str(loc[-1]), fields, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else f"; its keys are {', '.join(fields)}"
        return f"unknown key {loc[-1]!r} in {where}{hint}"
    key = ".".join(str(p) for p in loc)
    ctx = error.get("ctx") or {}
    if error["type"] == "value_error" and "error" in ctx:
        return f"{key + ': ' if key else ''}{ctx['error']}"
    shown = repr(error.get("input"))
    shown = shown if len(shown) <= 80 else shown[:60] + "..."
    return f"{key + ': ' if key else ''}{error['msg']}, got {shown}"


_MEMBERS = {"bool", "int", "float", "str"}


def validation_message(err: ValidationError) -> str:
    """Pydantic's errors of a sweep file as one line, with the key of each."""
    # a union of scalar types reports one error per member type: report it once, by kind
    grouped: dict[tuple, list[dict[str, Any]]] = {}
    for e in err.errors(include_url=False):
        loc = tuple(p for p in e["loc"] if p not in _MEMBERS)
        grouped.setdefault(loc, []).append({**e, "loc": loc, "members": set(e["loc"]) & _MEMBERS})
    messages = []
    for loc, group in grouped.items():
        members = set().union(*(e["members"] for e in group))
        if len(members) > 1:
            key = ".".join(str(p) for p in loc)
            kind = "a number" if members <= {"int", "float"} else "a number, a string or a boolean"
            shown = repr(group[0].get("input"))
            messages.append(f"{key}: must be {kind}, got {shown[:60]}")
        else:
            messages.append(_describe(group[0]))
    return "; ".join(m.replace("Input should be", "must be") for m in messages)
