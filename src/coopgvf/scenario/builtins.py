"""The built-in scenarios: the TOML files shipped in ``coopgvf/scenario/builtin``."""

from __future__ import annotations

import difflib
import tomllib
from importlib import resources
from typing import Any

from coopgvf.errors import ScenarioError

__all__ = ["builtin_description", "builtin_files", "builtin_names", "builtin_text"]


def builtin_files() -> dict[str, Any]:
    """The built-in scenario files by name (``importlib.resources`` traversables)."""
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
    ['crossing-2d', 'escort-c172', 'escort-c172-wind', 'obstacle-2d', 'paper-2d',
    'paper-2d-unicycle', 'paper-3d', 'paper-3d-fixed-wing', 'ring-2d']
    """
    return sorted(builtin_files())


def builtin_text(name: str) -> str:
    """The TOML text of a built-in scenario.

    Raises
    ------
    ScenarioError
        For an unknown name (the message lists the built-ins).
    """
    files = builtin_files()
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
