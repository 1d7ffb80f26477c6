"""Loading sweeps: sweep files, TOML text, and the built-in sweeps
(``coopgvf/studies/sweep/builtin/``)."""

from __future__ import annotations

import difflib
import os
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from coopgvf.errors import CoopGVFError
from coopgvf.studies.sweep.errors import SweepError
from coopgvf.studies.sweep.plan import Sweep
from coopgvf.studies.sweep.spec import SweepSpec, validation_message


def _builtin_files() -> dict[str, Any]:
    folder = resources.files("coopgvf.studies.sweep").joinpath("builtin")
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
    from coopgvf.scenario.loader import read_toml

    try:
        data = read_toml(text, source)
    except CoopGVFError as err:
        raise SweepError(str(err)) from err
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as err:
        raise SweepError(f"{source}: {validation_message(err)}") from err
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
        apply_overrides(read_toml(base_text, base_source), spec.overrides)
    except CoopGVFError as err:
        raise SweepError(f"{source}: base {spec.base!r}: {err}") from err
    return Sweep(spec, text, source, base_source, base_text)
