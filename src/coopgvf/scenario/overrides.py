"""Overrides of scenario values: ``KEY=VALUE`` strings applied to the parsed TOML before
validation.

``KEY`` is a dotted path with 0-based indices into lists of tables: ``agents.1.theta`` is the
second ``[[agents]]`` table (agent 2). ``VALUE`` is read as a TOML value when it is one
(numbers, booleans, ``[lists]``, ``"quoted strings"``, ``{inline = "tables"}``) and taken as a
plain string otherwise, so formulas need no quotes: ``target.turn_rate=0.2*sin(t)``.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Sequence
from typing import Any

from coopgvf.errors import ScenarioError
from coopgvf.scenario.base import show_value
from coopgvf.scenario.messages import integer_too_long

__all__ = ["apply_overrides", "parse_override"]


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
        raise ScenarioError(f"an override must be a string KEY=VALUE, got {show_value(text)}")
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
        raise ScenarioError(f"bad override {show_value(text)}: {integer_too_long(err)}") from None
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
