"""The writers' ways into an output folder: a whole folder claimed, or one file written.

:func:`claim_folder` checks, locks and recovers the folder of a run or a sweep before it is
written (the caller then writes with :class:`~coopgvf.base.output_folder.commit.Commit`);
:func:`write_managed` writes one file (an animation, a view, an export, a portrait) as a commit
that lists it in its folder's manifest: the one output policy of every writer is that an
existing file is replaced only when that manifest lists it unchanged.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder.commit import Commit, pending_commit, recover
from coopgvf.base.output_folder.lock import FolderLock
from coopgvf.base.output_folder.manifest import Manifest, check_replaceable, read_manifest
from coopgvf.base.output_folder.names import (
    COMMIT_PREFIX,
    ID,
    MANIFEST_NAME,
    OutputError,
    check_member,
    check_output_path,
    show,
)

__all__ = ["check_target", "claim_folder", "write_managed"]


def claim_folder(out: Path, kind: str) -> tuple[FolderLock, Manifest | None]:
    """Check and lock the output folder ``out`` of a ``kind`` (``"run"``, ``"sweep"``),
    finish what a killed command left there (:func:`recover`) and read its manifest.

    The caller releases the returned lock (also when it refuses the folder afterwards).

    Raises
    ------
    OutputError
        If ``out`` is unusable (a file, not UTF-8, a dangling link, not writable, cannot be
        probed), another command holds it, or its manifest is of another kind.
    """
    try:  # probing can fail too, e.g. EACCES under /proc: refuse it as one clear error
        if out.exists() and not out.is_dir():
            raise OutputError(f"output path {str(out)!r} exists and is not a directory")
        (out / MANIFEST_NAME).exists()
    except OSError as err:
        raise OutputError(
            f"output directory {str(out)!r} cannot be used: {err.strerror or err}"
        ) from err
    check_output_path(out, kind="directory")
    lock = FolderLock(out)
    lock.acquire()
    try:
        recover(out)
        manifest = read_manifest(out)
        if manifest is not None and manifest.kind != kind:
            held = {"run": "a coopgvf run", "sweep": "a coopgvf sweep"}.get(
                manifest.kind, "files of coopgvf's field, view, animate or export --out")
            raise OutputError(f"output directory {str(out)!r} holds {held}, not a {kind}; "
                              "choose another --out")
    except BaseException:
        lock.release()
        raise
    return lock, manifest


def check_target(target: str | os.PathLike, *, force: bool = True) -> Path:
    """Before anything is computed: refuse a ``target`` that :func:`write_managed` would
    refuse, reading only (the folder's manifest and the commits left in it are checked, and
    nothing is finished, locked or written).

    Raises
    ------
    OutputError
        As :func:`write_managed` would.
    """
    target = Path(target)
    folder = target.parent
    check_member(target.name, f"the file {show(target)} is not one a folder's manifest may "
                 "list:")
    if not folder.is_dir():
        return target
    for name in sorted(os.listdir(folder)):
        if name.startswith(COMMIT_PREFIX) and ID.fullmatch(name[len(COMMIT_PREFIX):]):
            pending_commit(folder, name)
    manifest = read_manifest(folder)
    check_replaceable(folder, [target.name], manifest)
    if not force and os.path.lexists(target):
        raise OutputError(f"{show(target)} exists; pass --force to replace a file coopgvf "
                          "wrote")
    return target


def write_managed(target: str | os.PathLike, produce: Callable[[Path], Any], *,
                  force: bool = True) -> Path:
    """Write one file with ``produce(path)`` as a commit that lists it in its folder's manifest.

    The folder is locked and what a killed command left there finished
    (:func:`recover`). An existing file of that name is replaced only if the folder's
    manifest lists it unchanged (:func:`check_replaceable`), and, when ``force`` is false,
    not even then. In a folder coopgvf does not manage yet (a user's folder for
    ``field --out FILE``) a manifest of kind ``"files"`` is started beside the file, listing
    it alone: it is how a later command knows that coopgvf wrote that file and may replace
    it. ``produce`` writes at the path it is given (inside the commit's stage folder).

    Raises
    ------
    OutputError
        If the file cannot be written (the message names ``target``), another command holds
        the folder, its manifest or a commit in it is not coopgvf's, ``target``'s name is
        not one a manifest may list, or ``target`` exists and is not coopgvf's to replace.
    """
    target = Path(target)
    folder = target.parent
    with FolderLock(folder):
        recover(folder)
        manifest = read_manifest(folder)
        check_target(target, force=force)
        with Commit(folder, kind=manifest.kind if manifest else "files",
                    run_id=manifest.run_id if manifest else None,
                    keep=lambda name: name != target.name) as commit:
            commit.write(target.name, produce)
            commit.commit()
    return target
