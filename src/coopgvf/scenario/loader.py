"""Loading scenario files and text (with overrides) into a validated :class:`Scenario`.

Every refusal is a :class:`~coopgvf.errors.ScenarioError` with a one-line message that starts
with the source (file name, built-in name or ``<text>``) and names the key path, e.g.
``paper-2d: field.k: must be positive (> 0), got -1``. TOML syntax errors keep tomllib's
``(at line L, column C)``; pydantic's errors are rewritten (:mod:`.messages`).

The jobs around loading live beside it: :mod:`.builtins` (the shipped scenarios),
:mod:`.overrides` (``KEY=VALUE``), :mod:`.messages` (pydantic's errors in one line) and
:mod:`.dump` (writing a scenario out).
"""

from __future__ import annotations

import errno
import os
import tomllib
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from coopgvf.errors import CoopGVFError, ScenarioError
from coopgvf.scenario.base import show_value
from coopgvf.scenario.builtins import builtin_files, builtin_names, builtin_text
from coopgvf.scenario.messages import describe_errors, integer_too_long, suggest
from coopgvf.scenario.overrides import apply_overrides
from coopgvf.scenario.scenario import Scenario

__all__ = ["load_scenario", "load_text", "read_toml"]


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
        raise ScenarioError(f"a scenario source must be a path or a name, got {show_value(source)}")
    path = Path(source)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ScenarioError(f"{path}: cannot read the scenario file: {err}") from err
        return load_text(text, overrides, source=str(path))
    name = os.fspath(source)
    if isinstance(name, str) and name in builtin_files():
        return load_text(builtin_text(name), overrides, source=name)
    if path.exists():
        raise ScenarioError(f"{path}: is not a file")
    if path.is_symlink():
        _broken_link(path)
    raise ScenarioError(
        f"no scenario file {name!r} and no built-in of that name"
        f"{suggest(name, builtin_names())}; built-ins: {', '.join(builtin_names())}"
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
        raise ScenarioError(f"{source}: scenario text must be a string, got {show_value(text)}")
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
        raise ScenarioError(f"{source}: invalid TOML: {integer_too_long(err)}") from None
    return data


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
        raise ScenarioError(f"{source}: {describe_errors(err)}") from err
    except CoopGVFError as err:  # pragma: no cover - validators' errors arrive wrapped
        raise ScenarioError(f"{source}: {err}") from err
