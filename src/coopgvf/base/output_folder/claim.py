"""The writers' ways into an output folder: a whole folder claimed, or one file written.

:func:`claim_folder` checks, locks and recovers the folder of a run or a sweep before it is
written (the caller then writes with :class:`~coopgvf.base.output_folder.commit.Commit`);
:func:`write_managed` writes one file (an animation, a view, an export, a portrait), as a commit
when the folder is one coopgvf manages.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopgvf.base.output_folder.commit import Commit, recover
from coopgvf.base.output_folder.lock import FolderLock
from coopgvf.base.output_folder.manifest import (
    Manifest,
    check_replaceable,
    is_managed,
    read_manifest,
)
from coopgvf.base.output_folder.names import (
    MANIFEST_NAME,
    OutputError,
    check_output_path,
    show,
)

__all__ = ["claim_folder", "write_managed"]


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
            raise OutputError(f"output directory {str(out)!r} holds a coopgvf {manifest.kind}, "
                              f"not a {kind}; choose another --out")
    except BaseException:
        lock.release()
        raise
    return lock, manifest


def write_managed(target: str | os.PathLike, produce: Callable[[Path], Any]) -> Path:
    """Write one file with ``produce(path)``; into a folder coopgvf manages, as a commit.

    In a managed folder (:func:`is_managed`) the folder is locked, an existing file of that
    name is replaced only if the manifest lists it unchanged (:func:`check_replaceable`), and
    the new file is added to the manifest. Elsewhere ``produce`` writes ``target`` directly
    (it is expected to write atomically).

    Raises
    ------
    OutputError
        If the file cannot be written (the message names ``target``) or, in a managed
        folder, if another command holds it or ``target`` is not coopgvf's to replace.
    """
    target = Path(target)
    folder = target.parent
    if not is_managed(folder):
        try:
            produce(target)
        except OSError as err:  # name the file, not the temporary one beside it
            raise OutputError(f"cannot write {show(target)}: {err.strerror or err}") from err
        return target
    with FolderLock(folder):
        recover(folder)
        manifest = read_manifest(folder)
        check_replaceable(folder, [target.name], manifest)
        with Commit(folder, kind=manifest.kind if manifest else "run",
                    run_id=manifest.run_id if manifest else None,
                    keep=lambda name: name != target.name) as commit:
            commit.write(target.name, produce)
            commit.commit()
    return target
