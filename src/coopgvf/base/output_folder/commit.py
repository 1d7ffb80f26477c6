"""The commits of an output folder: a change staged aside, switched in at once, finished if cut.

``.coopgvf-stage-<id>/``
    The files of a run being written. Nothing in the folder changes while a run computes and
    writes; a folder left by a killed command is removed by the next one.
``.coopgvf-commit-<id>/``
    The same folder once complete: renaming the stage to this name (one atomic step) commits
    the run. The files are then moved into place and the manifest last; a command killed in
    between leaves this folder, and the next command that writes into the folder finishes the
    moves (:func:`recover`), once it has checked that the commit is coopgvf's own
    (:func:`pending_commit`). Readers never finish it: they read the new run through it
    (:mod:`coopgvf.base.output_folder.settle`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder import safe
from coopgvf.base.output_folder.manifest import (
    Manifest,
    check_replaceable,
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
    SUBFOLDERS,
    OutputError,
    check_member,
    show,
)

__all__ = ["Commit", "pending_commit", "recover"]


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
        """The files staged so far, relative to the folder (plain files only)."""
        names = []
        for p in self.stage.rglob("*"):
            st = p.lstat()
            if stat.S_ISREG(st.st_mode) and not PART.fullmatch(p.name):
                names.append(p.relative_to(self.stage).as_posix())
        return sorted(names)

    def commit(self) -> list[Path]:
        """Switch the staged files in (see the class); returns their final paths.

        Raises
        ------
        OutputError
            Before anything changes, if a staged name is outside the folder's layout or a
            file it would replace is not coopgvf's (not listed unchanged in the manifest).
        """
        names = self.names()
        try:
            for name in names:
                check_member(name, "this commit")
            check_replaceable(self.directory, names, self.old)
            files = {}
            for name in names:
                with open(self.stage / name, "rb+") as f:
                    os.fsync(f.fileno())
                files[name] = file_entry(self.stage, name)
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
        _roll_forward(self.directory, done.name, pending_commit(self.directory, done.name))
        return [self.directory / n for n in names]

    def abort(self) -> None:
        """Discard the staged files (the folder is as before)."""
        shutil.rmtree(self.stage, ignore_errors=True)


def _foreign(directory: Path, name: str, why: str) -> OutputError:
    return OutputError(
        f"{show(directory / name)} is not an unfinished commit of coopgvf's ({why}), so "
        f"nothing in {show(directory)} is touched; move the folder's files you need away and "
        "remove it, or choose another --out"
    )


def pending_commit(directory: str | os.PathLike, name: str) -> Manifest | None:
    """The manifest of the commit ``directory/name`` if it is coopgvf's own and may be
    finished; None if it is finished (no manifest, only empty folders left).

    Its own: a real folder (not a link) holding a manifest in coopgvf's format (names
    confined, :meth:`~coopgvf.base.output_folder.manifest.Manifest.from_bytes`) and nothing
    else but the files that manifest lists, each a plain file with its hash; a listed file
    not in it must already be in place, with its hash; every place a file goes to or is
    removed from is reached without a link.

    Raises
    ------
    OutputError
        If it breaks one of these rules (the folder is foreign).
    """
    d = Path(directory)
    st = safe.entry_stat(d, name)
    if st is None or not stat.S_ISDIR(st.st_mode):
        raise _foreign(d, name, "it is a link or not a folder")
    commit_dir = d / name
    try:
        manifest = read_manifest(commit_dir)
    except OutputError as err:
        raise _foreign(d, name, str(err)) from None
    found = {}
    for p in commit_dir.rglob("*"):
        rel = p.relative_to(commit_dir).as_posix()
        pst = p.lstat()
        if stat.S_ISDIR(pst.st_mode) and rel in SUBFOLDERS:
            continue
        if rel == MANIFEST_NAME and manifest is not None:
            continue
        if not (manifest is not None and rel in manifest.files and safe.is_plain(pst)):
            raise _foreign(d, name, f"it holds {show(rel)}, which its manifest does not list")
        found[rel] = pst
    if manifest is None:
        return None
    for member, entry in manifest.files.items():
        source = commit_dir if member in found else d
        if not matches_entry(source, member, entry):
            raise _foreign(d, name, f"{show(member)} does not have the size and SHA-256 its "
                                    "manifest records")
    try:
        for member in (*manifest.files, *manifest.replaces):
            safe.entry_stat(d, member)  # a link on the way raises LinkError
    except safe.LinkError as err:
        raise _foreign(d, name, str(err).split(";")[0]) from None
    # until its manifest moves (last), the folder's manifest is the one this commit replaces:
    # it may remove or overwrite only what that one lists, unchanged
    current = read_manifest(d)
    listed = current.files if current is not None else {}
    for member, entry in manifest.replaces.items():
        if listed.get(member) != entry:
            raise _foreign(d, name, f"it would remove {show(member)}, which {MANIFEST_NAME} "
                                    "does not list so")
    for member in found:
        if safe.entry_stat(d, member) is not None and not (
                member in manifest.replaces and matches_entry(d, member, listed.get(member))):
            raise _foreign(d, name, f"it would replace {show(member)}, which is not a file "
                                    f"{MANIFEST_NAME} lists unchanged")
    return manifest


def _roll_forward(directory: Path, name: str, manifest: Manifest | None) -> None:
    """Move a checked commit's files into place, the manifest last; safe to repeat."""
    done = directory / name
    if manifest is not None:
        for member, entry in manifest.replaces.items():
            if member not in manifest.files and matches_entry(directory, member, entry):
                safe.unlink(directory, member)
                safe.remove_empty_dirs(directory, member)
        for member in manifest.files:
            if safe.plain(done, member):
                safe.move(done, member, directory, member)
        safe.move(done, MANIFEST_NAME, directory, MANIFEST_NAME)
        _fsync_dir(directory)
    shutil.rmtree(done, ignore_errors=True)


def _own_entries(d: Path, prefix: str) -> list[str]:
    return sorted(n for n in os.listdir(d)
                  if n.startswith(prefix) and ID.fullmatch(n[len(prefix):]))


def recover(directory: str | os.PathLike) -> None:
    """Finish or discard what a killed command left in ``directory`` (the caller holds its lock).

    Every commit left there is checked first (:func:`pending_commit`); then committed ones
    are rolled forward, uncommitted stages removed, and coopgvf's own ``.part`` files (by
    name: ``.<a file coopgvf writes>.<8 characters>.part``, plain files) in the folder, its
    ``figures/`` and its ``runs/`` are deleted. Nothing else is touched.

    Raises
    ------
    OutputError
        If a commit left there is not coopgvf's own (then nothing is touched).
    """
    d = Path(directory)
    if not d.is_dir():
        return
    commits = [(n, pending_commit(d, n)) for n in _own_entries(d, COMMIT_PREFIX)]
    for name, manifest in commits:
        _roll_forward(d, name, manifest)
    for name in _own_entries(d, STAGE_PREFIX):
        if stat.S_ISDIR(os.lstat(d / name).st_mode):
            shutil.rmtree(d / name, ignore_errors=True)
    for sub in ("", *SUBFOLDERS, "runs"):
        try:
            st = safe.entry_stat(d, sub) if sub else os.stat(d)
        except safe.LinkError:
            continue
        if st is None or not stat.S_ISDIR(st.st_mode):
            continue
        for leaf in os.listdir(d / sub if sub else d):
            m = PART.fullmatch(leaf)
            if m and OWN_NAME.fullmatch(m.group("name")):
                safe.unlink(d, f"{sub}/{leaf}" if sub else leaf)
