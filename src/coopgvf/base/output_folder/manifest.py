"""The manifest of an output folder: what coopgvf wrote there, the proof that a file is its own.

``.coopgvf-manifest.json`` lists every file coopgvf wrote in the folder with its size and
SHA-256, and the run id. ``--force`` replaces or removes a file only if the manifest lists it
with the same contents (:func:`check_replaceable`); a reader checks a file against it
(:func:`verify`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder.names import MANIFEST_NAME, OutputError, show

__all__ = [
    "Manifest",
    "check_replaceable",
    "file_digest",
    "file_entry",
    "is_managed",
    "matches_entry",
    "read_manifest",
    "verify",
]


@dataclasses.dataclass
class Manifest:
    """What coopgvf wrote in a folder: ``files`` maps a relative name to its size and SHA-256."""

    run_id: str
    kind: str = "run"
    files: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    #: Entries of the previous manifest to remove, if still unchanged, when this one commits.
    replaces: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    def to_json(self) -> str:
        from coopgvf import __version__

        data = {"format": 1, "kind": self.kind, "run_id": self.run_id,
                "coopgvf_version": __version__,
                "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "files": self.files, "replaces": self.replaces}
        return json.dumps(data, indent=1, sort_keys=True) + "\n"

    @classmethod
    def from_file(cls, path: Path) -> Manifest:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            files = {str(k): dict(v) for k, v in data["files"].items()}
            replaces = {str(k): dict(v) for k, v in data.get("replaces", {}).items()}
            return cls(str(data["run_id"]), str(data.get("kind", "run")), files, replaces)
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
            raise OutputError(f"{show(path)} cannot be read ({type(err).__name__}: {err}); "
                              "it is coopgvf's record of what it wrote there, so coopgvf "
                              "will not replace anything in this folder") from err


def read_manifest(directory: str | os.PathLike) -> Manifest | None:
    """The manifest of ``directory``, or None if there is none."""
    path = Path(directory) / MANIFEST_NAME
    if not path.is_file():
        return None
    return Manifest.from_file(path)


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a file, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def file_entry(path: Path) -> dict[str, Any]:
    """The manifest entry of the file ``path``: its size and SHA-256."""
    return {"size": path.stat().st_size, "sha256": file_digest(path)}


def matches_entry(path: Path, entry: Mapping[str, Any] | None) -> bool:
    """Whether ``path`` is a regular file (not a link) with the size and SHA-256 of ``entry``."""
    if entry is None or not path.is_file() or path.is_symlink():
        return False
    return path.stat().st_size == entry.get("size") and file_digest(path) == entry.get("sha256")


def verify(directory: str | os.PathLike, name: str) -> None:
    """Check ``directory/name`` against the folder's manifest, if it has one that lists it.

    Raises
    ------
    OutputError
        If the file differs from what coopgvf wrote (changed, or replaced by another file).
    """
    manifest = read_manifest(directory)
    entry = manifest.files.get(name) if manifest is not None else None
    if entry is not None and not matches_entry(Path(directory) / name, entry):
        raise OutputError(
            f"{show(Path(directory) / name)} is not the file coopgvf wrote there (its size or "
            f"SHA-256 differs from the folder's {MANIFEST_NAME}): it was changed or replaced "
            "after the run"
        )


def is_managed(directory: str | os.PathLike) -> bool:
    """Whether coopgvf manages ``directory`` (it holds a coopgvf manifest)."""
    return (Path(directory) / MANIFEST_NAME).is_file()


def check_replaceable(directory: str | os.PathLike, names: Iterable[str],
                      manifest: Manifest | None) -> None:
    """Refuse unless every existing ``directory/name`` is listed unchanged in ``manifest``.

    Raises
    ------
    OutputError
        Naming the first file that coopgvf did not write, or that changed since.
    """
    d = Path(directory)
    for name in names:
        path = d / name
        if not os.path.lexists(path):
            continue
        entry = manifest.files.get(name) if manifest is not None else None
        if entry is None:
            raise OutputError(
                f"{show(path)} was not written by coopgvf (no manifest of this folder lists "
                "it), so it is not replaced; move it away or choose another --out"
            )
        if not matches_entry(path, entry):
            raise OutputError(
                f"{show(path)} was changed after coopgvf wrote it, so it is not replaced; "
                "move it away or choose another --out"
            )
