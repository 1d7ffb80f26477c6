"""Pydantic's validation errors rewritten as our one-line messages, and the other message
helpers of the loader.

Unknown keys get a "did you mean" from :func:`difflib.get_close_matches` over the section's
keys; union tags are removed from key paths; at most three problems are listed.
"""

from __future__ import annotations

import difflib
import re
import sys
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from coopgvf.scenario.base import key_path, show_value
from coopgvf.scenario.scenario import Scenario

__all__ = ["describe_errors", "integer_too_long", "suggest"]


def integer_too_long(err: ValueError) -> str:
    """The message for tomllib's refusal of an integer literal of too many digits."""
    match = re.search(r"value has (\d+) digits", str(err))
    digits = f" of {match.group(1)} digits" if match else ""
    return (
        f"an integer{digits} is longer than the {sys.get_int_max_str_digits()} digits "
        "Python reads (and far beyond the float range, 1.8e+308)"
    )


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


def keys(model) -> list[str]:
    """The keys of a section's ``model``: its own first (``kind``, ...), then those every
    variant shares (``theta_unit`` of a path)."""
    own = set(vars(model).get("__annotations__", {}))
    fields = list(model.model_fields)
    return [f for f in fields if f in own] + [f for f in fields if f not in own]


def suggest(word: str, choices) -> str:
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
        fields = keys(model) if model is not None else []
        hint = suggest(loc[-1], fields)
        if hint:
            return f"unknown key {loc[-1]!r} in {_where(parts, None)}{hint}"
        return f"unknown key {loc[-1]!r} in {where}; its keys are {', '.join(fields)}"
    parts, _, _ = _walk(loc)
    key = key_path(*parts) if parts else ""
    prefix = f"{key}: " if key else ""
    if kind_of == "union_tag_invalid":
        tags = [t.strip("'") for t in str(ctx.get("expected_tags", "")).split(", ")]
        return (
            f"{key}.kind: unknown kind {ctx.get('tag')!r}{suggest(ctx.get('tag'), tags)}; "
            f"expected one of {', '.join(tags)}"
        )
    if kind_of == "union_tag_not_found":
        if not isinstance(error.get("input"), dict):
            return f"{prefix}must be a table, got {show_value(error.get('input'))}"
        return f"missing required key 'kind' in {key}"
    if kind_of == "value_error" and "error" in ctx:
        return f"{prefix}{ctx['error']}"
    if kind_of in ("model_type", "model_attributes_type", "dict_type"):
        return f"{prefix}must be a table, got {show_value(error.get('input'))}"
    if kind_of == "list_type":
        return f"{prefix}must be a list [...], got {show_value(error.get('input'))}"
    text = re.sub(r"^(Input|String|List|Value|Dictionary) should( be)?", r"must\2", msg)
    return f"{prefix}{text}, got {show_value(error.get('input'))}"


def describe_errors(err: ValidationError) -> str:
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
            fields = ", ".join(keys(model)) if model is not None else ""
            lines.append(f"unknown keys {names} in {_where(parts, kind)}; its keys are {fields}")
    unique = list(dict.fromkeys(lines))
    text = "; ".join(unique[:3])
    if len(unique) > 3:
        text += f"; and {len(unique) - 3} more"
    return text
