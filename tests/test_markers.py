"""The test tiers: the markers registered in ``pyproject.toml`` and the ones the tests use are
the same set, and ``make test-fast`` leaves out exactly the registered tiers.

``--strict-markers`` already refuses a marker that is used but not registered (at collection);
this checks the other direction (a registered tier that no test uses any more), and the
Makefile's selection, where a misspelt name would select everything without a word from pytest.
"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: pytest's own marks, which are registered by pytest itself.
BUILTIN = {"parametrize", "skip", "skipif", "xfail", "usefixtures", "filterwarnings"}


def registered() -> set[str]:
    """The names in ``[tool.pytest.ini_options] markers`` of pyproject.toml."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    lines = config["tool"]["pytest"]["ini_options"]["markers"]
    return {line.split(":", 1)[0].strip() for line in lines}


def used() -> dict[str, set[str]]:
    """``{marker: files}`` for every ``pytest.mark.NAME`` written in tests/ (decorators,
    ``pytestmark`` and ``pytest.param(marks=...)`` alike), pytest's own marks aside."""
    found: dict[str, set[str]] = {}
    for path in sorted((ROOT / "tests").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Attribute)
                and node.value.attr == "mark"
                and isinstance(node.value.value, ast.Name)
                and node.value.value.id == "pytest"
                and node.attr not in BUILTIN
            ):
                found.setdefault(node.attr, set()).add(path.name)
    return found


def fast_selection() -> str:
    """The ``-m`` expression of ``make test-fast`` (the Makefile's ``FAST`` variable)."""
    text = (ROOT / "Makefile").read_text(encoding="utf-8")
    match = re.search(r"^FAST\s*:?=\s*(.+)$", text, flags=re.M)
    assert match, "the Makefile defines no FAST selection for test-fast"
    assert '-m "$(FAST)"' in text, "test-fast does not select with $(FAST)"
    return match.group(1).strip()


def test_every_registered_marker_is_used_and_every_used_one_registered():
    tiers, seen = registered(), used()
    assert tiers, "no marker is registered in pyproject.toml"
    unused = tiers - set(seen)
    assert not unused, f"registered in pyproject.toml but used by no test: {sorted(unused)}"
    unknown = {name: sorted(files) for name, files in seen.items() if name not in tiers}
    assert not unknown, f"used but not registered in pyproject.toml: {unknown}"


def test_fast_target_leaves_out_exactly_the_registered_tiers():
    expression = fast_selection()
    words = expression.split()
    # "not a and not b and ...": every name negated, the names joined by "and"
    assert words[0::3] == ["not"] * len(words[0::3]), expression
    assert words[2::3] == ["and"] * len(words[2::3]), expression
    names = words[1::3]
    assert len(names) == len(set(names)), f"a tier is named twice: {expression}"
    assert set(names) == registered(), (
        f"make test-fast leaves out {sorted(names)}, the registered tiers are "
        f"{sorted(registered())}"
    )
