"""Writing a scenario out as TOML that the loader reads back into an equal scenario."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import tomli_w

if TYPE_CHECKING:  # pragma: no cover
    from coopgvf.scenario.scenario import Scenario

__all__ = ["dump_scenario"]

_SECTIONS = (
    "path", "target", "transform", "field", "agents", "edges", "ring", "solver", "communication"
)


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
    >>> from coopgvf.scenario import load_scenario, load_text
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
