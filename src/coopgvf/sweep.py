"""Parameter sweeps: many runs of one scenario with some values varied, on a Dask cluster.

A sweep file (TOML, validated strictly) names a base scenario, the values to vary and what
to record from every run::

    name = "gain-g"
    base = "paper-2d"            # a scenario file (relative to this file) or a built-in name
    mode = "grid"                # "grid": every combination; "zip": the i-th values together
    overrides = ["t_end=30"]     # applied to every run, before the swept values
    time_limit = 120             # optional: seconds of computing per run, then it fails

    [[parameters]]
    key = "field.g"              # an override key, as in ``coopgvf run --set``
    range = { start = 0.05, stop = 100, num = 14, spacing = "log" }

    [[parameters]]
    key = "field.k_c"
    values = [0.5, 1, 5]         # or random = { low, high, num, seed, distribution }

    [collect]
    times = [2, 5, 10, 15, 30]   # errors sampled at these times (s)
    thresholds = [1e-3]          # time after which the errors stay below each threshold
    summary = ["max_final_path_error", "min_field_norm"]

Every run is the base scenario loaded with ``overrides`` and then ``KEY=VALUE`` for each
swept parameter, simulated by :func:`run_point` on a worker; it returns a small record of
scalars. The records are written one file per run (``DIR/runs/<index>.json``) as they come
back, so an interrupted sweep resumes where it stopped, and are assembled into
``DIR/sweep.nc`` (an :class:`xarray.Dataset` with the swept parameters as dimensions) and
``DIR/sweep.csv`` (one row per run). A run that fails (an invalid scenario, a solver failure)
is recorded with ``status = "failed"`` and its message; the sweep goes on. With
``time_limit``, a run still integrating after that many seconds (wall clock, e.g. an adaptive
solver crawling through a near-singular input) stops and is recorded as failed.

Recorded quantities, per run (``NaN`` where they do not exist):

- ``coordination_error (..., time)``: ``max_ij |theta_i - theta_j - delta_ij|`` at each of
  ``collect.times`` (linear interpolation between stored samples; ``NaN`` after the end of the
  run); ``path_error (..., time)``: the largest path error over the agents.
- ``coordination_settle_time (..., threshold)``, ``path_settle_time (..., threshold)``: the
  first stored time after which every ``|coordination error|`` (every path error) stays below
  the threshold up to the end of the run; ``NaN`` if the last sample is above it or the run
  failed.
- the ``collect.summary`` fields of :meth:`coopgvf.result.SimulationResult.summary`,
  ``status``, ``message`` and ``wall_time`` (seconds spent by :func:`run_point`).

Examples
--------
>>> sweep = load_sweep_text('''
... name = "demo"
... base = "paper-2d"
... overrides = ["t_end=3"]
... [[parameters]]
... key = "field.g"
... values = [0.5, 1.0]
... [[parameters]]
... key = "field.k_c"
... range = {start = 1, stop = 100, num = 3, spacing = "log"}
... ''')
>>> sweep.dims, sweep.shape, sweep.n_runs
(('field.g', 'field.k_c'), (2, 3), 6)
>>> sweep.points()[4].overrides
('t_end=3', 'field.g=1.0', 'field.k_c=10.0')
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import hashlib
import io
import itertools
import json
import math
import os
import shutil
import sys
import time
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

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

from coopgvf.errors import CoopGVFError

__all__ = [
    "MAX_RUNS",
    "SUMMARY_FIELDS",
    "CollectSpec",
    "ParameterSpec",
    "Point",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "SweepSpec",
    "assemble",
    "builtin_sweep_names",
    "builtin_sweep_text",
    "cli_main",
    "load_sweep",
    "load_sweep_text",
    "plot_sweep",
    "read_records",
    "run_point",
    "run_sweep",
]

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
_OWN_FILES = ("sweep.json", "sweep.toml", "sweep.nc", "sweep.csv", "sweep.png")


class SweepError(CoopGVFError):
    """A sweep file, its output directory or its cluster was refused."""


# ----------------------------------------------------------------------------- the file


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


Scalar = StrictBool | StrictInt | StrictFloat | StrictStr
Count = Annotated[int, Field(strict=True, ge=1, le=MAX_RUNS)]
Real = StrictInt | StrictFloat


def _finite(*pairs: tuple[str, float]) -> None:
    for name, value in pairs:
        if not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")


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

        keys = [p.key for p in self.parameters]
        repeated = sorted({k for k in keys if keys.count(k) > 1})
        if repeated:
            raise ValueError(f"parameters: key {repeated[0]!r} is swept more than once")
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


def _validation_message(err: ValidationError) -> str:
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


# ----------------------------------------------------------------------------- the sweep


class Point(NamedTuple):
    """One run of a sweep: its flat ``index``, the swept ``values`` (in parameter order)
    and every override it is loaded with."""

    index: int
    values: tuple[Any, ...]
    overrides: tuple[str, ...]


def _toml_value(value: Any) -> str:
    """``value`` as TOML text, so that ``KEY=<text>`` reads it back exactly.

    Examples
    --------
    >>> _toml_value(0.1), _toml_value(3), _toml_value("0.2*sin(t)"), _toml_value(True)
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
                  fixed + tuple(f"{k}={_toml_value(v)}" for k, v in zip(dims, combo, strict=True)))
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


def _builtin_files() -> dict[str, Any]:
    folder = resources.files("coopgvf").joinpath("sweeps")
    if not folder.is_dir():  # pragma: no cover - a broken installation
        return {}
    return {
        e.name[: -len(".toml")]: e for e in folder.iterdir() if e.name.endswith(".toml")
    }


def builtin_sweep_names() -> list[str]:
    """Names of the built-in sweeps.

    Examples
    --------
    >>> "gain-g" in builtin_sweep_names()
    True
    """
    return sorted(_builtin_files())


def builtin_sweep_text(name: str) -> str:
    """The TOML text of a built-in sweep (a :class:`SweepError` names the built-ins)."""
    files = _builtin_files()
    if name not in files:
        close = difflib.get_close_matches(str(name), files, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise SweepError(
            f"no sweep file {name!r} and no built-in sweep of that name{hint}; "
            f"built-in sweeps: {', '.join(sorted(files))}"
        )
    return files[name].read_text(encoding="utf-8")


def load_sweep(source: str | os.PathLike) -> Sweep:
    """Load a sweep file, or a built-in sweep by name (an existing file wins).

    Raises
    ------
    SweepError
        For a missing file or unknown built-in, bad TOML, an invalid sweep or a base
        scenario that cannot be read (the scenario itself is validated per run).
    """
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise SweepError(f"{path}: cannot read the sweep file: {err}") from err
        return load_sweep_text(text, source=str(path), base_dir=path.resolve().parent)
    name = os.fspath(source)
    return load_sweep_text(builtin_sweep_text(str(name)), source=str(name), base_dir=None)


def load_sweep_text(
    text: str, *, source: str = "<text>", base_dir: str | os.PathLike | None = None
) -> Sweep:
    """Parse and validate sweep TOML text; ``base_dir`` is where a base file is looked for."""
    from coopgvf.scenario import apply_overrides, builtin_names, builtin_text

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"{source}: invalid TOML: {err}") from err
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as err:
        raise SweepError(f"{source}: {_validation_message(err)}") from err
    base_path = Path(base_dir or ".") / spec.base
    if base_dir is not None and base_path.is_file():
        try:
            base_text = base_path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise SweepError(f"{source}: base: cannot read {str(base_path)!r}: {err}") from err
        base_source = str(base_path)
    elif spec.base in builtin_names():
        base_text, base_source = builtin_text(spec.base), spec.base
    else:
        where = f" (looked for {str(base_path)!r})" if base_dir is not None else ""
        raise SweepError(
            f"{source}: base: no scenario file {spec.base!r}{where} and no built-in scenario "
            f"of that name; built-ins: {', '.join(builtin_names())}"
        )
    try:  # TOML syntax and override paths now; the scenario itself is validated per run
        apply_overrides(tomllib.loads(base_text), spec.overrides)
    except (tomllib.TOMLDecodeError, CoopGVFError) as err:
        raise SweepError(f"{source}: base {spec.base!r}: {err}") from err
    return Sweep(spec, text, source, base_source, base_text)


# ----------------------------------------------------------------------------- one run


def _worker_version() -> str:
    import coopgvf

    return coopgvf.__version__


def _sample(t: np.ndarray, values: np.ndarray, times: Sequence[float]) -> list[float | None]:
    """``max |values|`` over columns at each time (interpolated; None after the run)."""
    out: list[float | None] = []
    for when in times:
        if values.shape[1] == 0:
            out.append(0.0 if when <= t[-1] + 1e-9 else None)
        elif len(t) == 0 or when > t[-1] + 1e-9 * max(1.0, abs(t[-1])):
            out.append(None)
        else:
            cols = [np.interp(when, t, values[:, j]) for j in range(values.shape[1])]
            out.append(_number_or_none(np.max(np.abs(cols))))
    return out


def _settle(t: np.ndarray, values: np.ndarray, threshold: float) -> float | None:
    """First stored time after which every ``|values|`` stays below ``threshold``."""
    if values.shape[1] == 0:
        return float(t[0])
    worst = np.max(np.abs(values), axis=1)
    above = np.nonzero(~(worst < threshold))[0]
    if len(above) == 0:
        return float(t[0])
    last = above[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def _number_or_none(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def run_point(
    base_source: str,
    base_dir: str | None,
    overrides: Sequence[str],
    collect: Mapping[str, Any] | None = None,
    *,
    base_text: str | None = None,
    time_limit: float | None = None,
) -> dict[str, Any]:
    """Load the base scenario with ``overrides``, run it, and return a record of scalars.

    Pure and picklable (it imports what it needs), so it runs on any Dask worker that can
    import coopgvf. ``base_text``, when given, is the scenario's TOML (so workers need no
    access to the file) and ``base_source`` only names it in messages; otherwise
    ``base_source`` is a file (relative to ``base_dir``) or a built-in name.

    Never raises for a bad scenario or a failed run: the record's ``status`` is
    ``"success"`` or ``"failed"`` (``"interrupted"`` after Ctrl-C), with the ``message``.
    A run still integrating ``time_limit`` seconds (wall clock) after the call began stops
    and is recorded as failed.
    Warnings (e.g. about ``field.g > 1``) are kept in ``warnings``, not shown (recording
    them is process-wide, so give workers one thread each, as the local cluster does).
    ``None`` stands for "no value" (JSON has no NaN).

    Examples
    --------
    >>> rec = run_point("paper-2d", None, ["t_end=2", "field.k_c=-1"])
    >>> rec["status"], rec["message"]
    ('failed', 'invalid scenario: paper-2d: field.k_c: must be >= 0, got -1.0')
    >>> rec = run_point("paper-2d", None, ["t_end=2"], {"times": [1, 2, 3]})
    >>> rec["status"], rec["coordination_error"][2] is None
    ('success', True)
    >>> run_point("paper-2d", None, ["t_end=2"], time_limit=1e-9)["message"][:42]
    'run failed: over the time limit of 1e-09 s'
    """
    import traceback
    import warnings

    from coopgvf.errors import CoopGVFError
    from coopgvf.scenario import load_scenario, load_text

    start = time.perf_counter()
    collect = dict(collect or {})
    times = [float(t) for t in collect.get("times", ())]
    thresholds = [float(t) for t in collect.get("thresholds", (1e-3,))]
    fields = list(collect.get("summary", ()))
    record: dict[str, Any] = {
        "status": "failed",
        "message": "",
        "t_final": None,
        "coordination_error": [None] * len(times),
        "path_error": [None] * len(times),
        "coordination_settle_time": [None] * len(thresholds),
        "path_settle_time": [None] * len(thresholds),
        "summary": dict.fromkeys(fields),
        "warnings": [],
        "traceback": None,
    }
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if base_text is not None:
                scenario = load_text(base_text, list(overrides), source=base_source)
            else:
                where = Path(base_dir or ".") / base_source
                source = where if base_dir is not None and where.is_file() else base_source
                scenario = load_scenario(source, list(overrides))
        except CoopGVFError as err:
            record["message"] = f"invalid scenario: {err}"
        except Exception as err:
            record["message"] = f"invalid scenario: {type(err).__name__}: {err}"
            record["traceback"] = traceback.format_exc()
        else:
            try:
                result = scenario.run(progress=_deadline(start, time_limit))
            except _OverTime as err:
                record["message"] = f"run failed: {err}"
            except CoopGVFError as err:
                record["message"] = f"run failed: {err}"
            except Exception as err:
                record["message"] = f"run failed: {type(err).__name__}: {err}"
                record["traceback"] = traceback.format_exc()
            else:
                _fill(record, result, times, thresholds, fields)
    record["warnings"] = sorted({str(w.message) for w in caught})
    record["wall_time"] = time.perf_counter() - start
    return record


class _OverTime(Exception):
    """A run went on past the sweep's time limit."""


def _deadline(start: float, limit: float | None):
    """A progress callback that stops a run ``limit`` seconds after ``start`` (or None)."""
    if limit is None:
        return None
    end = start + float(limit)

    def check(t: float) -> None:
        if time.perf_counter() > end:
            raise _OverTime(f"over the time limit of {limit:g} s (wall clock), at t = {t:.6g} s")

    return check


def _fill(record, result, times, thresholds, fields) -> None:
    t = np.asarray(result.t, dtype=float)
    coord = np.asarray(result.coordination_error, dtype=float).reshape(len(t), -1)
    path = np.asarray(result.path_error, dtype=float).reshape(len(t), -1)
    record["status"] = result.status
    failed = result.status == "failed"
    record["message"] = f"run failed: {result.message}" if failed else result.message
    record["t_final"] = float(t[-1])
    record["coordination_error"] = _sample(t, coord, times)
    record["path_error"] = _sample(t, path, times)
    if result.success:
        record["coordination_settle_time"] = [_settle(t, coord, h) for h in thresholds]
        record["path_settle_time"] = [_settle(t, path, h) for h in thresholds]
    summary = result.summary()
    record["summary"] = {f: _number_or_none(summary.get(f)) for f in fields}


# ----------------------------------------------------------------------------- assembling


def _coordinate(values: list[Any]) -> np.ndarray:
    """A coordinate array: numbers as float (ints kept), anything mixed as text."""
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float)
    return np.array([v if isinstance(v, str) else _toml_value(v) for v in values], dtype=str)


def _nan(value: Any) -> float:
    return float("nan") if value is None else float(value)


def assemble(sweep: Sweep, records: Mapping[int, Mapping[str, Any]]):
    """The sweep's :class:`xarray.Dataset` from the records by index.

    Runs without a record get ``status = "pending"``. Dimensions: one per parameter in mode
    ``grid``; ``run`` in mode ``zip`` (with a coordinate per parameter along it); plus
    ``time`` (``collect.times``) and ``threshold`` (``collect.thresholds``).
    """
    import xarray as xr

    from coopgvf import __version__

    c = sweep.spec.collect
    shape, n = sweep.shape, sweep.n_runs
    grid = sweep.spec.mode == "grid"
    dims = sweep.dims if grid else ("run",)
    status = np.full(n, "pending", dtype=object)
    message = np.full(n, "", dtype=object)
    wall = np.full(n, np.nan)
    per_time = {k: np.full((n, len(c.times)), np.nan) for k in ("coordination_error",
                                                                 "path_error")}
    per_threshold = {k: np.full((n, len(c.thresholds)), np.nan)
                     for k in ("coordination_settle_time", "path_settle_time")}
    summary = {f: np.full(n, np.nan) for f in c.summary}
    for i, rec in records.items():
        if not 0 <= i < n:
            continue
        status[i], message[i] = str(rec.get("status", "failed")), str(rec.get("message", ""))
        wall[i] = _nan(rec.get("wall_time"))
        for k, arr in (*per_time.items(), *per_threshold.items()):
            got = rec.get(k) or []
            if len(got) == arr.shape[1]:
                arr[i] = [_nan(v) for v in got]
        for f, arr in summary.items():
            arr[i] = _nan((rec.get("summary") or {}).get(f))

    def shaped(a: np.ndarray) -> np.ndarray:
        return a.reshape(shape + a.shape[1:])

    data: dict[str, Any] = {
        "status": (dims, shaped(status).astype(str), {"long_name": "success, failed, pending"}),
        "message": (dims, shaped(message).astype(str)),
        "wall_time": (dims, shaped(wall), {"units": "s", "long_name": "wall time of the run"}),
    }
    if c.times:
        data["coordination_error"] = (
            (*dims, "time"), shaped(per_time["coordination_error"]),
            {"units": "rad", "long_name": "max over edges of |theta_i - theta_j - delta_ij|"})
        data["path_error"] = ((*dims, "time"), shaped(per_time["path_error"]),
                              {"units": "m", "long_name": "max over agents of the path error"})
    if c.thresholds:
        data["coordination_settle_time"] = (
            (*dims, "threshold"), shaped(per_threshold["coordination_settle_time"]),
            {"units": "s", "long_name": "time after which every |coordination error| stays "
             "below the threshold (NaN: never, or the run failed)"})
        data["path_settle_time"] = (
            (*dims, "threshold"), shaped(per_threshold["path_settle_time"]),
            {"units": "s", "long_name": "time after which every path error stays below the "
             "threshold (NaN: never, or the run failed)"})
    for f, arr in summary.items():
        data[f] = (dims, shaped(arr), {"long_name": f"summary field {f}"})
    coords: dict[str, Any] = {}
    if grid:
        for key, values in zip(sweep.dims, sweep.values, strict=True):
            coords[key] = (key, _coordinate(values))
    else:
        coords["run"] = ("run", np.arange(n))
        for key, values in zip(sweep.dims, sweep.values, strict=True):
            coords[key] = ("run", _coordinate(values))
    if c.times:
        coords["time"] = ("time", np.array(c.times, dtype=float), {"units": "s"})
    if c.thresholds:
        coords["threshold"] = ("threshold", np.array(c.thresholds, dtype=float))
    attrs = {
        "name": sweep.name,
        "description": sweep.spec.description,
        "base": sweep.spec.base,
        "mode": sweep.spec.mode,
        "parameters": json.dumps(list(sweep.dims)),
        "overrides": json.dumps(list(sweep.spec.overrides)),
        "sweep_digest": sweep.digest,
        "sweep_file": sweep.text,
        "base_scenario": sweep.base_text,
        "coopgvf_version": __version__,
        "runs": n,
        "runs_finished": int(sum(s != "pending" for s in status)),
        "runs_failed": int(sum(s not in ("success", "pending") for s in status)),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _csv_text(sweep: Sweep, records: Mapping[int, Mapping[str, Any]]) -> str:
    c = sweep.spec.collect
    header = ["index", *sweep.dims, "status", "message", "wall_time"]
    header += [f"coordination_error@t={t:g}" for t in c.times]
    header += [f"path_error@t={t:g}" for t in c.times]
    header += [f"coordination_settle_time@{h:g}" for h in c.thresholds]
    header += [f"path_settle_time@{h:g}" for h in c.thresholds]
    header += list(c.summary)

    def cell(value: Any) -> Any:
        return "" if value is None else value

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for point in sweep.points():
        rec = records.get(point.index, {})
        row = [point.index, *point.values, rec.get("status", "pending"), rec.get("message", ""),
               cell(rec.get("wall_time"))]
        for k, count in (("coordination_error", len(c.times)), ("path_error", len(c.times)),
                         ("coordination_settle_time", len(c.thresholds)),
                         ("path_settle_time", len(c.thresholds))):
            got = rec.get(k) or [None] * count
            row += [cell(v) for v in got]
        row += [cell((rec.get("summary") or {}).get(f)) for f in c.summary]
        writer.writerow(row)
    return buf.getvalue()


def read_records(directory: str | os.PathLike) -> dict[int, dict[str, Any]]:
    """The finished runs' records in ``DIR/runs/`` by index (unreadable files are skipped,
    so that run is done again)."""
    records: dict[int, dict[str, Any]] = {}
    folder = Path(directory) / "runs"
    if not folder.is_dir():
        return records
    for path in folder.glob("*.json"):
        if not path.stem.isdigit():
            continue
        try:
            rec = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and rec.get("index") == int(path.stem):
            records[int(path.stem)] = rec
    return records


# ----------------------------------------------------------------------------- running


@dataclasses.dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    directory: Path
    n_runs: int
    n_skipped: int  #: finished in an earlier, interrupted call
    n_computed: int  #: run by this call
    n_failed: int  #: records (old and new) whose status is not success
    n_pending: int  #: runs without a record (interrupted, or lost with a worker)
    wall_time: float
    interrupted: bool
    failures: list[tuple[int, str]]  #: (index, message) of the failed runs, by index
    lost: list[tuple[int, str]] = dataclasses.field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.n_pending == 0


def _prepare_directory(sweep: Sweep, out: Path, force: bool) -> None:
    from coopgvf.io import atomic_write, prepare_output

    meta = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise SweepError(f"output path {str(out)!r} exists and is not a directory")
    if force:
        shutil.rmtree(out / "runs", ignore_errors=True)
        for name in _OWN_FILES:
            (out / name).unlink(missing_ok=True)
    elif meta.is_file():
        try:
            old = json.loads(meta.read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise SweepError(f"{str(meta)!r} cannot be read ({err}); pass --force to start "
                             "again") from err
        if old.get("digest") != sweep.digest:
            done = len(read_records(out))
            raise SweepError(
                f"output directory {str(out)!r} holds a sweep with a different definition "
                f"({old.get('name', '?')!r}, {done} finished runs); use another --out, or pass "
                "--force to discard those runs"
            )
    elif (out / "runs").exists():
        raise SweepError(f"output directory {str(out)!r} holds runs/ but no sweep.json; use "
                         "another --out, or pass --force to discard it")
    prepare_output(out, force=force)
    (out / "runs").mkdir(exist_ok=True)
    from coopgvf import __version__

    info = {"name": sweep.name, "digest": sweep.digest, "runs": sweep.n_runs,
            "shape": list(sweep.shape), "dims": list(sweep.dims),
            "coopgvf_version": __version__, "definition": sweep.definition()}
    text = json.dumps(info, indent=2) + "\n"
    atomic_write(meta, lambda p: p.write_text(text, encoding="utf-8"))
    atomic_write(out / "sweep.toml", lambda p: p.write_text(sweep.text, encoding="utf-8"))


def _kernel_threads_per_worker(n_workers: int) -> str:
    """``COOPGVF_THREADS`` for each of ``n_workers`` local workers (the compiled kernel's).

    The caller's ``COOPGVF_THREADS`` when set (checked by the kernel), else the cores this
    process may use divided between the workers (at least 1), so that a sweep of swarms does
    not run more threads than cores.
    """
    env = os.environ.get("COOPGVF_THREADS", "").strip()
    if env:
        return env
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return str(max(1, cores // max(1, n_workers)))


@contextmanager
def _dask_client(workers: int | None, scheduler: str | None):
    """A connected :class:`distributed.Client`, closed (with its local cluster) on exit."""
    import logging

    import distributed

    cluster = client = None
    try:
        if scheduler:
            try:
                client = distributed.Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as err:
                raise SweepError(f"cannot connect to the Dask scheduler at {scheduler!r}: "
                                 f"{err}") from err
            try:
                client.wait_for_workers(1, timeout=60)
            except TimeoutError as err:
                raise SweepError(f"the Dask scheduler at {scheduler!r} has no workers "
                                 "(waited 60 s)") from err
        else:
            n_workers = workers or 2
            cluster = distributed.LocalCluster(
                n_workers=n_workers,
                threads_per_worker=1,
                # the compiled kernel's threads: the machine's cores shared between workers
                env={"COOPGVF_THREADS": _kernel_threads_per_worker(n_workers)},
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                # no dashboard; its HTTP routes on a free loopback port (not 8787, which a
                # second cluster on the machine would find taken)
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                silence_logs=logging.ERROR,
            )
            client = distributed.Client(cluster)
        try:
            versions = client.run(_worker_version)
        except Exception as err:
            raise SweepError(f"the Dask workers cannot import coopgvf: {err}") from err
        from coopgvf import __version__

        other = sorted({v for v in versions.values() if v != __version__})
        if other:
            import warnings

            warnings.warn(f"the Dask workers run coopgvf {', '.join(other)}, this is "
                          f"{__version__}", UserWarning, stacklevel=3)
        yield client
    finally:
        # shutting down (above all after Ctrl-C, which the workers receive too) makes
        # distributed log cancelled tasks and killed processes: expected here, not news
        log = logging.getLogger("distributed")
        level = log.level
        log.setLevel(logging.CRITICAL)
        try:
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
        finally:
            log.setLevel(level)


def _progress_bar(total: int, done: int, enabled: bool):
    if not enabled:
        return None, None
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    task = bar.add_task("runs", total=total, completed=done, failed=0)
    return bar, task


def run_sweep(
    sweep: Sweep | str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = False,
    figures: bool = True,
    on_record: Callable[[int, dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Run every point of ``sweep`` not finished yet in ``out`` and write the results.

    Parameters
    ----------
    sweep : Sweep or str or path
        A sweep, or a sweep file / built-in name for :func:`load_sweep`.
    out : str or path, optional
        Output directory (default ``out/<name>``). If it holds this sweep's runs from an
        earlier call, those are kept and not run again; a different sweep there is refused
        unless ``force``, which discards it.
    workers : int, optional
        Worker processes of the local cluster (default 2). Not with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``) whose workers can import
        coopgvf; by default a local cluster is started and stopped.
    progress : bool
        Show a progress bar over runs on stderr.
    figures : bool
        Write ``sweep.png`` (:func:`plot_sweep`) for a grid of one or two numeric parameters.
    on_record : callable, optional
        Called with ``(index, record)`` after each record is written (a
        ``KeyboardInterrupt`` raised there interrupts the sweep like Ctrl-C).

    Returns
    -------
    SweepOutcome
        Counts, and whether the sweep was interrupted; ``sweep.nc`` and ``sweep.csv`` are
        written in every case (runs not done yet have ``status = "pending"``).
    """
    from coopgvf.io import atomic_write

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    if scheduler and workers is not None:
        raise SweepError("--workers sets the size of the local cluster; it cannot be used "
                         "with --scheduler (the scheduler's cluster has its own workers)")
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise SweepError(f"--workers must be >= 1, got {workers!r}")
    start = time.perf_counter()
    directory = Path(out) if out is not None else Path("out") / sweep.name
    _prepare_directory(sweep, directory, force)
    records = read_records(directory)
    points = sweep.points()
    records = {i: r for i, r in records.items() if i < len(points)}
    todo = [p for p in points if p.index not in records]
    n_skipped = len(records)
    computed, lost = 0, []
    interrupted = False
    collect = sweep.collect()
    if todo:
        bar, task = _progress_bar(len(points), n_skipped, progress)
        failed_count = sum(r.get("status") != "success" for r in records.values())
        try:
            if bar is not None:
                bar.start()
            with _dask_client(workers, scheduler) as client:
                import uuid

                import distributed

                tag = uuid.uuid4().hex[:8]
                futures = {}
                for p in todo:
                    future = client.submit(
                        run_point, sweep.base_source, None, list(p.overrides), collect,
                        base_text=sweep.base_text, time_limit=sweep.spec.time_limit,
                        key=f"coopgvf-run-{tag}-{p.index}",
                        pure=False,
                    )
                    futures[future] = p
                try:
                    for future in distributed.as_completed(list(futures)):
                        p = futures.pop(future)
                        try:
                            result = future.result()
                        except Exception as err:  # the worker died, cannot unpickle, ...
                            lost.append((p.index, f"{type(err).__name__}: {err}"))
                            continue
                        finally:
                            future.release()
                        if result.get("status") == "interrupted":
                            lost.append((p.index, str(result.get("message", ""))))
                            continue
                        rec = {"index": p.index,
                               "parameters": dict(zip(sweep.dims, p.values, strict=True)),
                               "overrides": list(p.overrides), **result}
                        text = json.dumps(rec, indent=1) + "\n"
                        atomic_write(directory / "runs" / f"{p.index}.json",
                                     lambda f, text=text: f.write_text(text, encoding="utf-8"))
                        records[p.index] = rec
                        computed += 1
                        failed_count += rec["status"] != "success"
                        if bar is not None:
                            bar.update(task, advance=1, failed=failed_count)
                        if on_record is not None:
                            on_record(p.index, rec)
                except KeyboardInterrupt:
                    interrupted = True
                    client.cancel(list(futures))
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if bar is not None:
                bar.stop()
    _write_outputs(sweep, directory, records, figures=figures)
    failures = sorted((i, str(r.get("message", ""))) for i, r in records.items()
                      if r.get("status") != "success")
    return SweepOutcome(
        directory=directory,
        n_runs=len(points),
        n_skipped=n_skipped,
        n_computed=computed,
        n_failed=len(failures),
        n_pending=len(points) - len(records),
        wall_time=time.perf_counter() - start,
        interrupted=interrupted,
        failures=failures,
        lost=sorted(lost),
    )


def _write_outputs(sweep: Sweep, directory: Path, records, *, figures: bool) -> None:
    from coopgvf.io import atomic_write

    ds = assemble(sweep, records)
    atomic_write(directory / "sweep.nc", lambda p: ds.to_netcdf(p, engine="netcdf4"))
    text = _csv_text(sweep, records)
    atomic_write(directory / "sweep.csv", lambda p: p.write_text(text, encoding="utf-8"))
    if figures and _plottable(ds):
        fig = plot_sweep(ds)
        atomic_write(directory / "sweep.png", lambda p: fig.savefig(p, format="png", dpi=120))


# ----------------------------------------------------------------------------- figure


def _plottable(ds) -> bool:
    params = json.loads(ds.attrs.get("parameters", "[]"))
    return (
        ds.attrs.get("mode") == "grid"
        and 1 <= len(params) <= 2
        and all(np.issubdtype(ds[p].dtype, np.number) for p in params)
        and ("time" in ds.dims or "threshold" in ds.dims)
    )


def plot_sweep(ds, *, x: str | None = None, hue: str | None = None,
               xmarks: Sequence[float] = ()):
    """Collected errors against one swept parameter, one colour per value of another.

    One panel per collected time (the coordination error there, log scale), then one per
    threshold with the times to stay below it (coordination and path errors). ``x``
    defaults to the first parameter and ``hue`` to the second (if any); ``xmarks`` draws
    dotted vertical lines (e.g. a bound on ``x``). Returns a
    :class:`matplotlib.figure.Figure` (not registered with pyplot).
    """
    import matplotlib
    from matplotlib.figure import Figure

    params = json.loads(ds.attrs.get("parameters", "[]"))
    x = x or params[0]
    hue = hue if hue is not None else next((p for p in params if p != x), None)
    xs = ds[x].values.astype(float)
    hues = list(ds[hue].values) if hue else [None]
    colors = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, max(len(hues), 1)))
    times = list(ds["time"].values) if "time" in ds.dims else []
    thresholds = list(ds["threshold"].values) if "threshold" in ds.dims else []
    panels = len(times) + len(thresholds)
    ncols = min(3, panels)
    nrows = math.ceil(panels / ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.4 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    logx = bool(np.all(xs > 0) and xs.max() / xs.min() > 20)

    def pick(var, h, **sel):
        da = ds[var].sel(**sel)
        return (da.sel({hue: h}) if hue else da).transpose(x).values.astype(float)

    for ax, when in zip(axes, times, strict=False):
        for h, color in zip(hues, colors, strict=True):
            y = pick("coordination_error", h, time=when)
            ax.plot(xs, np.where(y > 0, y, np.nan), "o-", ms=3, color=color,
                    label=f"{hue} = {h:g}" if hue else None)
        ax.set_yscale("log")
        ax.set_title(f"coordination error at t = {when:g} s")
        ax.set_ylabel("max |theta_i - theta_j - delta_ij| (rad)")
    for ax, level in zip(axes[len(times):], thresholds, strict=False):
        for h, color in zip(hues, colors, strict=True):
            ax.plot(xs, pick("coordination_settle_time", h, threshold=level), "o-", ms=3,
                    color=color, label=f"coordination, {hue} = {h:g}" if hue else "coordination")
            ax.plot(xs, pick("path_settle_time", h, threshold=level), "x--", ms=3, lw=0.8,
                    color=color, label="path" if h == hues[0] else None)
        ax.set_title(f"time after which errors stay < {level:g}")
        ax.set_ylabel("time (s); no point: not within the run")
    for ax in axes[:panels]:
        if logx:
            ax.set_xscale("log")
        ax.set_xlabel(x)
        ax.grid(True, which="major", alpha=0.3)
        for mark in xmarks:
            ax.axvline(mark, color="0.4", ls=":", lw=1)
    for ax in axes[panels:]:
        ax.set_visible(False)
    if hue:
        axes[0].legend(fontsize="small")
    if thresholds:
        axes[len(times)].legend(fontsize="x-small")
    fig.suptitle(f"sweep {ds.attrs.get('name', '')}")
    return fig


# ----------------------------------------------------------------------------- command


def cli_main(args) -> int:
    """``coopgvf sweep SWEEP [--workers N] [--scheduler ADDRESS] [--out DIR] [--force]``.

    Exit codes: 0 every run succeeded; 1 the sweep finished but some runs failed (recorded
    in the results); 130 interrupted (resume with the same command).
    """
    sweep = load_sweep(args.sweep)
    outcome = run_sweep(
        sweep,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        progress=sys.stderr.isatty(),
    )
    where = outcome.directory
    skipped = f", {outcome.n_skipped} done earlier" if outcome.n_skipped else ""
    rate = outcome.n_computed / outcome.wall_time if outcome.wall_time > 0 else 0.0
    print(f"{sweep.name}: {outcome.n_computed} runs in {outcome.wall_time:.1f} s "
          f"({rate:.2g} runs/s){skipped}; {outcome.n_failed} failed, "
          f"{outcome.n_pending} not run; results in {where} (sweep.nc, sweep.csv)")
    for index, message in outcome.lost[:5]:
        print(f"coopgvf: run {index} was lost: {message}", file=sys.stderr)
    if outcome.interrupted:
        print(f"coopgvf: sweep interrupted with {outcome.n_pending} of {outcome.n_runs} runs "
              "not done; run the same command again to resume", file=sys.stderr)
        return 130
    if outcome.n_pending:
        print(f"coopgvf: {outcome.n_pending} of {outcome.n_runs} runs were lost to worker "
              "errors; run the same command again to retry them", file=sys.stderr)
        return 1
    if outcome.n_failed:
        for index, message in outcome.failures[:5]:
            print(f"coopgvf: run {index} failed: {message}", file=sys.stderr)
        more = outcome.n_failed - min(5, outcome.n_failed)
        tail = f" ({more} more in sweep.csv)" if more else ""
        print(f"coopgvf: {outcome.n_failed} of {outcome.n_runs} runs failed{tail}",
              file=sys.stderr)
        if getattr(args, "debug", False):
            for rec in read_records(where).values():
                if rec.get("traceback"):
                    print(rec["traceback"], file=sys.stderr)
                    break
        return 1
    return 0
