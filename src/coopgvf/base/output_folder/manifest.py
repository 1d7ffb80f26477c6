"""The manifest of an output folder: what coopgvf wrote there, the proof that a file is its own.

``.coopgvf-manifest.json`` lists every file coopgvf wrote in the folder with its size and
SHA-256, and the run id. ``--force`` replaces or removes a file only if the manifest lists it
with the same contents (:func:`check_replaceable`); a reader checks a file against it
(:func:`verify`). A manifest is checked whole when it is read (:meth:`Manifest.from_bytes`):
coopgvf's format, every name confined to the folder's layout
(:func:`~coopgvf.base.output_folder.names.member_problem`), no two names that differ only in
case. One that breaks a rule makes the folder foreign: nothing in it is replaced or removed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder import safe
from coopgvf.base.output_folder.names import MANIFEST_NAME, OutputError, member_problem, show

__all__ = [
    "KINDS",
    "Manifest",
    "check_replaceable",
    "file_digest",
    "file_entry",
    "is_managed",
    "matches_entry",
    "read_manifest",
    "verify",
]

#: The kinds of folder coopgvf manages: a run's, a sweep's, and a folder where it wrote single
#: files (``field --out``, ``view --out``, ``animate --out``, ``export --out``).
KINDS = ("run", "sweep", "files")
_SHA = re.compile(r"[0-9a-f]{64}")
_ID = re.compile(r"[0-9A-Za-z_-]{1,64}")
#: More files than any folder coopgvf writes lists (a run writes about 20).
_MAX_FILES = 10_000


def _entries(data: object, key: str) -> dict[str, dict[str, Any]]:
    if not isinstance(data, dict) or len(data) > _MAX_FILES:
        raise ValueError(f"{key!r} is not a table of at most {_MAX_FILES} files")
    out: dict[str, dict[str, Any]] = {}
    folded: dict[str, str] = {}
    for name, entry in data.items():
        problem = member_problem(name)
        if problem is not None:
            raise ValueError(f"{key!r} lists {show(name)}, which is {problem}")
        if name.casefold() in folded:
            raise ValueError(f"{key!r} lists {show(folded[name.casefold()])} and {show(name)}, "
                             "which differ only in case")
        folded[name.casefold()] = name
        if not (isinstance(entry, dict) and type(entry.get("size")) is int
                and entry["size"] >= 0 and isinstance(entry.get("sha256"), str)
                and _SHA.fullmatch(entry["sha256"])):
            raise ValueError(f"{key!r} gives {show(name)} no size and SHA-256")
        out[name] = {"size": entry["size"], "sha256": entry["sha256"]}
    return out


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
    def from_bytes(cls, raw: bytes, path: Path) -> Manifest:
        """The manifest in ``raw`` (read from ``path``), checked whole.

        Raises
        ------
        OutputError
            If it is not JSON in coopgvf's format, lists a name outside the folder's layout
            (``..``, an absolute path, a hidden ``.coopgvf-`` name, a folder other than
            ``figures/``) or two names that differ only in case.
        """
        try:
            data = json.loads(raw.decode("utf-8"))
            if not isinstance(data, dict) or data.get("format") != 1:
                raise ValueError("it is not in coopgvf's format 1")
            kind = data.get("kind", "run")
            if kind not in KINDS:
                raise ValueError(f"its kind {kind!r} is not one of {', '.join(KINDS)}")
            run_id = data.get("run_id")
            if not isinstance(run_id, str) or not _ID.fullmatch(run_id):
                raise ValueError("its run id is not a short plain text")
            files = _entries(data.get("files"), "files")
            replaces = _entries(data.get("replaces", {}), "replaces")
            return cls(run_id, kind, files, replaces)
        except (ValueError, TypeError) as err:
            raise OutputError(f"{show(path)} is not a manifest coopgvf wrote ({err}), so "
                              "coopgvf reads and replaces nothing in this folder") from err


def read_manifest(directory: str | os.PathLike, name: str = MANIFEST_NAME) -> Manifest | None:
    """The manifest of ``directory`` (or the one at ``name`` below it), None if there is none.

    Raises
    ------
    OutputError
        If it is not coopgvf's (:meth:`Manifest.from_bytes`), or not a plain file (a link,
        a hard link, a FIFO, a folder).
    """
    path = Path(directory) / name
    st = safe.entry_stat(directory, name)
    if st is None:
        return None
    raw = safe.read_bytes(directory, name) if safe.is_plain(st) else None
    if raw is None:
        raise OutputError(f"{show(path)} is not a plain file (a link, a hard link, a FIFO or "
                          "a folder), so it is not a manifest coopgvf wrote and coopgvf reads "
                          "and replaces nothing in this folder")
    return Manifest.from_bytes(raw, path)


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a file, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def file_entry(directory: str | os.PathLike, name: str) -> dict[str, Any]:
    """The manifest entry of the plain file ``directory/name``: its size and SHA-256.

    Raises
    ------
    OutputError
        If it is not a plain file.
    """
    found = safe.digest(directory, name)
    if found is None:
        raise OutputError(f"{show(Path(directory) / name)} is not a plain file")
    return {"size": found[0], "sha256": found[1]}


def matches_entry(directory: str | os.PathLike, name: str,
                  entry: Mapping[str, Any] | None) -> bool:
    """Whether ``directory/name`` is a plain file (no link on the way, one link itself) with
    the size and SHA-256 of ``entry``."""
    if entry is None:
        return False
    st = None
    try:
        st = safe.entry_stat(directory, name)
    except safe.LinkError:
        return False
    if not safe.is_plain(st) or st.st_size != entry.get("size"):
        return False
    found = safe.digest(directory, name)
    return found is not None and found == (entry.get("size"), entry.get("sha256"))


def verify(directory: str | os.PathLike, name: str, manifest: Manifest | None = None) -> None:
    """Check ``directory/name`` against ``manifest`` (default: the folder's), if it lists it.

    Raises
    ------
    OutputError
        If the file differs from what coopgvf wrote (changed, or replaced by another file).
    """
    manifest = read_manifest(directory) if manifest is None else manifest
    entry = manifest.files.get(name) if manifest is not None else None
    if entry is not None and not matches_entry(directory, name, entry):
        raise OutputError(
            f"{show(Path(directory) / name)} is not the file coopgvf wrote there (its size or "
            f"SHA-256 differs from the folder's {MANIFEST_NAME}): it was changed or replaced "
            "after the run"
        )


def is_managed(directory: str | os.PathLike) -> bool:
    """Whether ``directory`` holds something at the manifest's name (read it to check it)."""
    try:
        return safe.entry_stat(directory, MANIFEST_NAME) is not None
    except (OSError, safe.LinkError):
        return False


def check_replaceable(directory: str | os.PathLike, names: Iterable[str],
                      manifest: Manifest | None) -> None:
    """Refuse unless every existing ``directory/name`` is listed unchanged in ``manifest``.

    Something at a name that is not a plain file (a link, a hard link, a FIFO, a folder), or
    below a link, is never coopgvf's.

    Raises
    ------
    OutputError
        Naming the first file that coopgvf did not write, or that changed since.
    """
    d = Path(directory)
    for name in names:
        path = d / name
        if safe.entry_stat(d, name) is None:  # raises LinkError for a link on the way
            continue
        entry = manifest.files.get(name) if manifest is not None else None
        if entry is None:
            raise OutputError(
                f"{show(path)} was not written by coopgvf (no manifest of this folder lists "
                "it), so it is not replaced; move it away or choose another --out"
            )
        if not matches_entry(d, name, entry):
            raise OutputError(
                f"{show(path)} was changed after coopgvf wrote it, so it is not replaced; "
                "move it away or choose another --out"
            )
