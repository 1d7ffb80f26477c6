"""The commits of an output folder: a change staged aside, switched in at once, finished if cut.

``.coopgvf-stage-<id>/``
    The files of a run being written. Nothing in the folder changes while a run computes and
    writes; a folder left by a killed command is removed by the next one.
``.coopgvf-commit-<id>/``
    The same folder once complete: renaming the stage to this name (one atomic step) commits
    the run. The files are then moved into place and the manifest last; a command killed in
    between leaves this folder, and the next command (or reader) finishes the moves
    (:func:`recover`). So the folder is always exactly the previous run or exactly the new one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder.manifest import (
    Manifest,
    file_entry,
    matches_entry,
    read_manifest,
)
from coopgvf.base.output_folder.names import (
    COMMIT_PREFIX,
    ID,
    MANIFEST_NAME,
    OWN_NAME,
    PART,
    STAGE_PREFIX,
    OutputError,
    show,
)

__all__ = ["Commit", "recover"]


def _fsync_dir(directory: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class Commit:
    """The files of one change to a managed folder, staged and then switched in together.

    The caller holds the folder's :class:`~coopgvf.base.output_folder.lock.FolderLock`. Files
    are written at :meth:`path` (inside the stage folder), then :meth:`commit` makes them the
    folder's: ``keep`` entries of the old manifest stay listed (the files are not touched);
    every other entry of the old manifest is replaced by a new file of that name or removed (if
    still unchanged). :meth:`abort` (also on an exception inside ``with``) discards the stage.
    """

    def __init__(self, directory: str | os.PathLike, *, kind: str = "run",
                 run_id: str | None = None, keep: Callable[[str], bool] | None = None):
        self.directory = Path(directory)
        self.kind = kind
        self.old = read_manifest(self.directory)
        self.run_id = run_id or uuid.uuid4().hex
        self.keep = keep or (lambda name: False)
        self._id = uuid.uuid4().hex
        self.stage = self.directory / f"{STAGE_PREFIX}{self._id}"
        self.stage.mkdir()

    def __enter__(self) -> Commit:
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is not None:
            self.abort()

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` (relative to the folder; parents created)."""
        p = self.stage / name
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def write(self, name: str, writer: Callable[[Path], Any]) -> None:
        """Call ``writer(path)`` for the file ``name``; a failure names the final file.

        Raises
        ------
        OutputError
            If ``writer`` raises :class:`OSError` (a full disk, a file too large) or the
            :class:`RuntimeError` of the NetCDF library.
        """
        try:
            writer(self.path(name))
        except (OSError, RuntimeError) as err:
            reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
            if isinstance(err, RuntimeError) and "HDF" in reason:
                reason += " (is the disk full?)"
            final = self.directory / name
            where = Path(err.filename) if isinstance(err, OSError) and err.filename else None
            if where is not None and where.is_relative_to(self.stage):
                final = self.directory / where.relative_to(self.stage)  # a file inside name/
            raise OutputError(f"cannot write {show(final)}: {reason}; "
                              f"{self._nothing_kept()}") from err

    def _nothing_kept(self) -> str:
        before = "the earlier run" if self.old is not None else "what it held before"
        return f"nothing of this run was kept and {show(self.directory)} holds {before}"

    def names(self) -> list[str]:
        """The files staged so far, relative to the folder."""
        return sorted(p.relative_to(self.stage).as_posix() for p in self.stage.rglob("*")
                      if p.is_file() and not PART.fullmatch(p.name))

    def commit(self) -> list[Path]:
        """Switch the staged files in (see the class); returns their final paths."""
        names = self.names()
        try:
            files = {}
            for name in names:
                p = self.stage / name
                with open(p, "rb+") as f:
                    os.fsync(f.fileno())
                files[name] = file_entry(p)
            old = self.old.files if self.old is not None else {}
            keep = {n: e for n, e in old.items() if self.keep(n) and n not in files}
            replaces = {n: e for n, e in old.items() if n not in keep}
            manifest = Manifest(self.run_id, self.kind, {**keep, **files}, replaces)
            (self.stage / MANIFEST_NAME).write_text(manifest.to_json(), encoding="utf-8")
            _fsync_dir(self.stage)
            done = self.directory / f"{COMMIT_PREFIX}{self._id}"
            os.rename(self.stage, done)  # the commit: from here on the new run is the folder's
        except OSError as err:
            self.abort()
            raise OutputError(f"cannot commit the files in {show(self.directory)}: "
                              f"{err.strerror or err}; {self._nothing_kept()}") from err
        except BaseException:
            self.abort()
            raise
        _fsync_dir(self.directory)
        _roll_forward(self.directory, done)
        return [self.directory / n for n in names]

    def abort(self) -> None:
        """Discard the staged files (the folder is as before)."""
        shutil.rmtree(self.stage, ignore_errors=True)


def _roll_forward(directory: Path, done: Path) -> None:
    """Move a committed stage's files into place, the manifest last; safe to repeat."""
    path = done / MANIFEST_NAME
    if path.is_file():
        manifest = Manifest.from_file(path)
        for name, entry in manifest.replaces.items():
            if name not in manifest.files and matches_entry(directory / name, entry):
                (directory / name).unlink()
                _remove_empty_parents(directory, name)
        for name in manifest.files:
            src = done / name
            if src.is_file():
                (directory / name).parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, directory / name)
        os.replace(path, directory / MANIFEST_NAME)
        _fsync_dir(directory)
    shutil.rmtree(done, ignore_errors=True)


def _remove_empty_parents(directory: Path, name: str) -> None:
    parent = (directory / name).parent
    while parent != directory and parent.is_relative_to(directory):
        try:
            parent.rmdir()
        except OSError:
            return
        parent = parent.parent


def recover(directory: str | os.PathLike) -> None:
    """Finish or discard what a killed command left in ``directory`` (the caller holds its lock).

    A committed stage is rolled forward, an uncommitted one removed, and coopgvf's own
    ``.part`` files (by name: ``.<a file coopgvf writes>.<8 characters>.part``) in the folder,
    its ``figures/`` and its ``runs/`` are deleted. Nothing else is touched.
    """
    d = Path(directory)
    if not d.is_dir():
        return
    entries = sorted(d.iterdir(), key=lambda p: p.name)
    for p in entries:
        if (p.name.startswith(COMMIT_PREFIX) and ID.fullmatch(p.name[len(COMMIT_PREFIX):])
                and p.is_dir()):
            _roll_forward(d, p)
    for p in entries:
        if (p.name.startswith(STAGE_PREFIX) and ID.fullmatch(p.name[len(STAGE_PREFIX):])
                and p.is_dir()):
            shutil.rmtree(p, ignore_errors=True)
    for folder in (d, d / "figures", d / "runs"):
        if not folder.is_dir() or folder.is_symlink():
            continue
        for p in folder.iterdir():
            m = PART.fullmatch(p.name)
            if m and OWN_NAME.fullmatch(m.group("name")) and p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)
