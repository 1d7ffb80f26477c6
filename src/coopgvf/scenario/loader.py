"""Loading scenario files (with overrides), the built-in scenarios, and writing scenarios out.

Every refusal is a :class:`~coopgvf.errors.ScenarioError` with a one-line message that starts
with the source (file name, built-in name or ``<text>``) and names the key path, e.g.
``paper-2d: field.k: must be positive (> 0), got -1``. TOML syntax errors keep tomllib's
``(at line L, column C)``; pydantic's errors are rewritten (unknown keys get a "did you mean"
from :func:`difflib.get_close_matches` over the section's keys).

Overrides are ``KEY=VALUE`` strings applied to the parsed TOML before validation. ``KEY`` is a
dotted path with 0-based indices into lists of tables: ``agents.1.theta`` is the second
``[[agents]]`` table (agent 2). ``VALUE`` is read as a TOML value when it is one (numbers,
booleans, ``[lists]``, ``"quoted strings"``, ``{inline = "tables"}``) and taken as a plain
string otherwise, so formulas need no quotes: ``target.turn_rate=0.2*sin(t)``.
"""

from __future__ import annotations

import difflib
import errno
import os
import re
import sys
import tomllib
import typing
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel, ValidationError

from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.scenario.models import Scenario, _show, key_path

__all__ = [
    "apply_overrides",
    "builtin_description",
    "builtin_names",
    "builtin_text",
    "dump_scenario",
    "load_scenario",
    "load_text",
    "parse_override",
    "read_toml",
]

_SECTIONS = (
    "path", "target", "transform", "field", "agents", "edges", "ring", "solver", "communication"
)


# ----------------------------------------------------------------------------- built-ins


def _builtin_files() -> dict[str, Any]:
    folder = resources.files("coopgvf.scenario").joinpath("builtin")
    return {
        entry.name[: -len(".toml")]: entry
        for entry in folder.iterdir()
        if entry.name.endswith(".toml")
    }


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted.

    Examples
    --------
    >>> builtin_names()  # doctest: +NORMALIZE_WHITESPACE
    ['escort-c172', 'escort-c172-wind', 'paper-2d', 'paper-2d-unicycle', 'paper-3d',
    'paper-3d-fixed-wing', 'ring-2d']
    """
    return sorted(_builtin_files())


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Raises
    ------
    ScenarioError
        For an unknown name (the message lists the built-ins).
    """
    files = _builtin_files()
    if name not in files:
        close = difflib.get_close_matches(str(name), files, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(
            f"no built-in scenario {name!r}{hint}; built-ins: {', '.join(sorted(files))}"
        )
    return files[name].read_text(encoding="utf-8")


def builtin_description(name: str) -> str:
    """The ``description`` line of a built-in scenario.

    Examples
    --------
    >>> builtin_description("paper-2d")
    'Simulation 1 of the paper: two robots on an ellipse carried by a unicycle'
    """
    return str(tomllib.loads(builtin_text(name)).get("description", ""))


# ----------------------------------------------------------------------------- overrides


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``"KEY=VALUE"`` into the key's parts and the value.

    Examples
    --------
    >>> parse_override("field.k=[2, 2]")
    (['field', 'k'], [2, 2])
    >>> parse_override("target.turn_rate = 0.2*sin(t)")
    (['target', 'turn_rate'], '0.2*sin(t)')
    >>> parse_override("solver.method=rk4")
    (['solver', 'method'], 'rk4')
    """
    if not isinstance(text, str):
        raise ScenarioError(f"an override must be a string KEY=VALUE, got {_show(text)}")
    key, eq, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not eq:
        raise ScenarioError(f"bad override {text!r}: expected KEY=VALUE, e.g. t_end=30")
    parts = [p.strip() for p in key.split(".")]
    if not key or not all(parts):
        raise ScenarioError(
            f"bad override {text!r}: the key must be a dotted path such as solver.step"
        )
    try:
        raw.encode("utf-8")
    except UnicodeEncodeError:
        raise ScenarioError(f"bad override {text!r}: the value is not valid text") from None
    try:
        parsed = tomllib.loads(f"v = {raw}")
    except (tomllib.TOMLDecodeError, RecursionError):
        return parts, raw
    except ValueError as err:  # an integer of more digits than Python converts
        raise ScenarioError(f"bad override {_show(text)}: {_too_long(err)}") from None
    if set(parsed) != {"v"}:  # e.g. a value containing a newline and another key
        raise ScenarioError(f"bad override {text!r}: the value must be a single TOML value")
    return parts, parsed["v"]


def _is_index(part: str) -> bool:
    """Whether a key part is a list index: ASCII digits only (``str.isdigit`` also accepts
    ``'²'`` and ``'١'``, which ``int`` reads differently or not at all).

    Examples
    --------
    >>> _is_index("10"), _is_index("\u00b2"), _is_index("\u0661")
    (True, False, False)
    """
    return part.isascii() and part.isdigit()


def _index(node: list, part: str, where: str, text: str) -> int:
    if not _is_index(part):
        raise ScenarioError(
            f"bad override {text!r}: {where} is a list; index it from 0, e.g. {where}.0"
        )
    k = int(part)
    if k >= len(node):
        valid = f"0..{len(node) - 1}" if node else "none: the list is empty"
        raise ScenarioError(
            f"bad override {text!r}: {where} has {len(node)} entries (indices {valid})"
        )
    return k


def apply_overrides(data: dict[str, Any], overrides: Sequence[str] | str) -> dict[str, Any]:
    """A copy of ``data`` with the ``KEY=VALUE`` overrides applied in order.

    Missing tables on the way are created (validation then refuses keys the models do not
    have); list entries are addressed by 0-based index and must exist.

    Examples
    --------
    >>> apply_overrides({"agents": [{"theta": 0.0}, {"theta": 0.0}]}, ["agents.1.theta=0.5"])
    {'agents': [{'theta': 0.0}, {'theta': 0.5}]}
    >>> apply_overrides({}, ["solver.step=0.01"])
    {'solver': {'step': 0.01}}
    """
    import copy

    if isinstance(overrides, str):
        overrides = [overrides]
    data = copy.deepcopy(data)
    for text in overrides:
        parts, value = parse_override(text)
        node: Any = data
        for depth, part in enumerate(parts[:-1]):
            where = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                node = node[_index(node, part, ".".join(parts[:depth]), text)]
                continue
            if not isinstance(node, dict):
                raise ScenarioError(
                    f"bad override {text!r}: {'.'.join(parts[:depth])} is not a table"
                )
            if part not in node:
                if _is_index(parts[depth + 1]):
                    raise ScenarioError(f"bad override {text!r}: there is no list {where!r}")
                node[part] = {}
            node = node[part]
        last = parts[-1]
        if isinstance(node, list):
            node[_index(node, last, ".".join(parts[:-1]), text)] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise ScenarioError(f"bad override {text!r}: {'.'.join(parts[:-1])} is not a table")
    return data


# ----------------------------------------------------------------------------- loading


def load_scenario(source: str | os.PathLike, overrides: Sequence[str] = ()) -> Scenario:
    """Load a scenario file, or a built-in by name, and apply overrides.

    Parameters
    ----------
    source : str or path
        An existing file (any suffix; ``.toml`` by convention), or a built-in name
        (:func:`builtin_names`). An existing file wins over a built-in of the same name.
    overrides : sequence of str
        ``KEY=VALUE`` strings (see the module docstring).

    Raises
    ------
    ScenarioError
        For a missing file, an unknown built-in, bad TOML, a bad override or an invalid
        scenario.

    Examples
    --------
    >>> sc = load_scenario("ring-2d", ["ring.agents=5", "t_end=2"])
    >>> sc.ring.agents, sc.t_end
    (5, 2.0)
    """
    if not isinstance(source, str | os.PathLike):
        raise ScenarioError(f"a scenario source must be a path or a name, got {_show(source)}")
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ScenarioError(f"{path}: cannot read the scenario file: {err}") from err
        return load_text(text, overrides, source=str(path))
    name = os.fspath(source)
    if isinstance(name, str) and name in _builtin_files():
        return load_text(builtin_text(name), overrides, source=name)
    if path.exists():
        raise ScenarioError(f"{path}: is not a file")
    if path.is_symlink():
        _broken_link(path)
    raise ScenarioError(
        f"no scenario file {name!r} and no built-in of that name"
        f"{_suggest(name, builtin_names())}; built-ins: {', '.join(builtin_names())}"
    )


def load_text(text: str, overrides: Sequence[str] = (), source: str = "<text>") -> Scenario:
    """Parse and validate scenario TOML text (after applying ``overrides``).

    Examples
    --------
    >>> sc = load_text(builtin_text("paper-3d"), ["t_end=5"])
    >>> sc.dimension, sc.t_end, len(sc.agents)
    (3, 5.0, 4)
    """
    if not isinstance(text, str):
        raise ScenarioError(f"{source}: scenario text must be a string, got {_show(text)}")
    data = read_toml(text, source)
    data = apply_overrides(data, overrides)
    return _validate(data, source)


def read_toml(text: str, source: str = "<text>") -> dict[str, Any]:
    """Parse TOML text (a scenario's or a sweep's) into a dict, refusing in one line.

    A leading UTF-8 byte-order mark (some editors write one) is skipped; a syntax error keeps
    tomllib's ``(at line L, column C)``; an integer of more digits than Python converts
    (4300) is named as such.

    Raises
    ------
    ScenarioError
        ``<source>: invalid TOML: ...``.

    Examples
    --------
    >>> read_toml("\ufeffa = 1")
    {'a': 1}
    >>> read_toml("a = 1" + "0" * 5000, "x.toml")
    Traceback (most recent call last):
    ...
    coopgvf.errors.ScenarioError: x.toml: invalid TOML: an integer of 5001 digits is longer \
than the 4300 digits Python reads (and far beyond the float range, 1.8e+308)
    """
    text = text.removeprefix("\ufeff")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        message = str(err)
        if message.endswith("(at end of document)"):
            last = text.rsplit("\n", 1)[-1]
            where = f"(at end of document, line {text.count(chr(10)) + 1}, column {len(last) + 1})"
            message = message[: -len("(at end of document)")] + where
        raise ScenarioError(f"{source}: invalid TOML: {message}") from err
    except RecursionError:
        raise ScenarioError(f"{source}: invalid TOML: nested too deeply") from None
    except ValueError as err:  # an integer of more digits than Python converts
        raise ScenarioError(f"{source}: invalid TOML: {_too_long(err)}") from None
    return data


def _too_long(err: ValueError) -> str:
    """The message for tomllib's refusal of an integer literal of too many digits."""
    match = re.search(r"value has (\d+) digits", str(err))
    digits = f" of {match.group(1)} digits" if match else ""
    return (
        f"an integer{digits} is longer than the {sys.get_int_max_str_digits()} digits "
        "Python reads (and far beyond the float range, 1.8e+308)"
    )


def _broken_link(path: Path) -> typing.NoReturn:
    """Refuse a scenario path that is a symbolic link to nothing, or a loop of links."""
    try:
        path.resolve(strict=True)
    except RuntimeError:  # Python < 3.13 raises RuntimeError for a loop
        raise ScenarioError(f"{path}: is a loop of symbolic links") from None
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise ScenarioError(f"{path}: is a loop of symbolic links") from None
        target = os.readlink(path)
        raise ScenarioError(
            f"{path}: is a symbolic link to {target!r}, which does not exist"
        ) from None
    raise ScenarioError(f"{path}: is not a file")


def _validate(data: dict[str, Any], source: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(f"{source}: {_describe_errors(err)}") from err
    except CoopGVFError as err:  # pragma: no cover - validators' errors arrive wrapped
        raise ScenarioError(f"{source}: {err}") from err


# ----------------------------------------------------------------------------- messages


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation refers to (through unions, lists, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    if typing.get_origin(annotation) is typing.Annotated:
        return _models_in(typing.get_args(annotation)[0])
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out.extend(_models_in(arg))
    return out


def _is_list(annotation: Any) -> bool:
    if typing.get_origin(annotation) is typing.Annotated:
        return _is_list(typing.get_args(annotation)[0])
    return typing.get_origin(annotation) is list


def _kinds(model: type[BaseModel]) -> tuple[str, ...]:
    info = model.model_fields.get("kind")
    return typing.get_args(info.annotation) if info is not None else ()


def _walk(loc: tuple) -> tuple[list[str | int], type[BaseModel] | None, str | None]:
    """Split a pydantic ``loc`` into the user's key path (union tags removed), the model
    reached at its end (None if the path ends at a value) and the kind of that model."""
    model: type[BaseModel] | None = Scenario
    kind = None
    parts: list[str | int] = []
    i = 0
    while i < len(loc):
        item = loc[i]
        info = model.model_fields.get(item) if model is not None else None
        if info is None:
            parts.extend(loc[i:])
            return parts, None, None
        parts.append(item)
        i += 1
        candidates = _models_in(info.annotation)
        if not candidates:
            parts.extend(loc[i:])
            return parts, None, None
        if _is_list(info.annotation):
            if i >= len(loc):
                return parts, None, None
            parts.append(loc[i])
            i += 1
        model, kind = candidates[0], None
        if len(candidates) > 1:
            if i >= len(loc):
                return parts, None, None
            tag = loc[i]
            i += 1
            model = next((m for m in candidates if tag in _kinds(m)), None)
            kind = str(tag)
    return parts, model, kind


def _where(parts: list[str | int], kind: str | None) -> str:
    if not parts:
        return "the scenario"
    text = key_path(*parts)
    return f"{text} (kind {kind!r})" if kind else text


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _describe(error: dict[str, Any]) -> str:
    loc, kind_of, msg = tuple(error["loc"]), error["type"], error["msg"]
    ctx = error.get("ctx") or {}
    if kind_of in ("extra_forbidden", "missing"):
        parts, model, kind = _walk(loc[:-1])
        where = _where(parts, kind)
        if kind_of == "missing":
            return f"missing required key {loc[-1]!r} in {where}"
        fields = list(model.model_fields) if model is not None else []
        hint = _suggest(loc[-1], fields)
        if hint:
            return f"unknown key {loc[-1]!r} in {_where(parts, None)}{hint}"
        return f"unknown key {loc[-1]!r} in {where}; its keys are {', '.join(fields)}"
    parts, _, _ = _walk(loc)
    key = key_path(*parts) if parts else ""
    prefix = f"{key}: " if key else ""
    if kind_of == "union_tag_invalid":
        tags = [t.strip("'") for t in str(ctx.get("expected_tags", "")).split(", ")]
        return (
            f"{key}.kind: unknown kind {ctx.get('tag')!r}{_suggest(ctx.get('tag'), tags)}; "
            f"expected one of {', '.join(tags)}"
        )
    if kind_of == "union_tag_not_found":
        if not isinstance(error.get("input"), dict):
            return f"{prefix}must be a table, got {_show(error.get('input'))}"
        return f"missing required key 'kind' in {key}"
    if kind_of == "value_error" and "error" in ctx:
        return f"{prefix}{ctx['error']}"
    if kind_of in ("model_type", "model_attributes_type", "dict_type"):
        return f"{prefix}must be a table, got {_show(error.get('input'))}"
    if kind_of == "list_type":
        return f"{prefix}must be a list [...], got {_show(error.get('input'))}"
    text = re.sub(r"^(Input|String|List|Value|Dictionary) should( be)?", r"must\2", msg)
    return f"{prefix}{text}, got {_show(error.get('input'))}"


def _describe_errors(err: ValidationError) -> str:
    errors = err.errors(include_url=False)
    unknown: dict[tuple, list[dict[str, Any]]] = {}
    for e in errors:
        if e["type"] == "extra_forbidden":
            unknown.setdefault(tuple(e["loc"][:-1]), []).append(e)
    # a misspelt key shows up as unknown and as missing: report it once, as unknown
    explained = set()
    for parent, group in unknown.items():
        _, model, _ = _walk(parent)
        fields = list(model.model_fields) if model is not None else []
        for e in group:
            explained.update(
                (parent, m) for m in difflib.get_close_matches(str(e["loc"][-1]), fields, n=1)
            )
    errors = [
        e
        for e in errors
        if not (e["type"] == "missing" and (tuple(e["loc"][:-1]), e["loc"][-1]) in explained)
    ]
    lines = []
    for e in errors:
        group = unknown.get(tuple(e["loc"][:-1])) if e["type"] == "extra_forbidden" else None
        if group is None or len(group) == 1:
            lines.append(_describe(e))
        elif group[0] is e:
            parts, model, kind = _walk(tuple(e["loc"][:-1]))
            names = ", ".join(repr(g["loc"][-1]) for g in group)
            fields = ", ".join(model.model_fields) if model is not None else ""
            lines.append(f"unknown keys {names} in {_where(parts, kind)}; its keys are {fields}")
    unique = list(dict.fromkeys(lines))
    text = "; ".join(unique[:3])
    if len(unique) > 3:
        text += f"; and {len(unique) - 3} more"
    return text


# ----------------------------------------------------------------------------- dumping


def _value(value: Any) -> str:
    if isinstance(value, dict):  # inline table, e.g. communication.dropouts entries
        items = (f"{k} = {_value(v)}" for k, v in value.items() if v is not None)
        return "{" + ", ".join(items) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return tomli_w.dumps({"v": value})[len("v = ") : -1]


def _table(data: dict[str, Any]) -> list[str]:
    return [f"{key} = {_value(value)}" for key, value in data.items() if value is not None]


def dump_scenario(scenario: Scenario) -> str:
    """TOML text that :func:`load_text` reads back into an equal :class:`Scenario`.

    Numbers given as formulas are written as their values; functions of time and path or
    transform formulas keep their text. Every key is written, defaults included.

    Examples
    --------
    >>> sc = load_scenario("paper-2d")
    >>> load_text(dump_scenario(sc)) == sc
    True
    >>> print(dump_scenario(sc).splitlines()[4])
    t_end = 15.0
    """
    data = scenario.model_dump(mode="python")
    lines = [
        f"# coopgvf scenario {scenario.name!r}",
        *_table({k: v for k, v in data.items() if k not in _SECTIONS}),
    ]
    for section in _SECTIONS:
        value = data.get(section)
        if value is None or value == []:
            continue
        if isinstance(value, list):
            for item in value:
                lines += ["", f"[[{section}]]", *_table(item)]
        else:
            lines += ["", f"[{section}]", *_table(value)]
    return "\n".join(lines) + "\n"
