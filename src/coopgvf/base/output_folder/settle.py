"""The readers' way into an output folder: the folder read as it is, never written.

:func:`settle` is what a command that only reads a run's folder (``plot``'s reading of the
data, ``view``, ``animate``, ``export``, :func:`coopgvf.outputs.run_data.read_results`) does
to find a file. It changes nothing, takes no lock and finishes no commit (that is the next
writer's job, :func:`coopgvf.base.output_folder.commit.recover`). A commit a killed command
left half done is read through: once it is checked to be coopgvf's own
(:func:`~coopgvf.base.output_folder.commit.pending_commit`), a file still in it is read from
there and checked against its manifest, so what is read is the new run, never a mix; a
commit another process is making now is waited for. A folder whose manifest or commit breaks
a rule is refused whole.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from coopgvf.base.output_folder import safe
from coopgvf.base.output_folder.commit import pending_commit
from coopgvf.base.output_folder.lock import busy
from coopgvf.base.output_folder.manifest import read_manifest, verify
from coopgvf.base.output_folder.names import COMMIT_PREFIX, ID, OutputError, show

__all__ = ["settle"]


def _commits(directory: Path) -> list[str]:
    try:
        names = os.listdir(directory)
    except OSError:
        return []
    return sorted(n for n in names
                  if n.startswith(COMMIT_PREFIX) and ID.fullmatch(n[len(COMMIT_PREFIX):]))


def settle(directory: str | os.PathLike, name: str = "results.nc", *,
           wait: float = 60.0) -> Path:
    """Where to read the file ``name`` of the run in ``directory``, changing nothing there.

    The file is reached without following a link below ``directory`` and checked against
    the manifest that governs it (the folder's, or an unfinished commit's); a commit that
    another process is making now is waited for (up to ``wait`` seconds). Returns
    ``directory/name`` when nothing is there (the caller says so).

    Raises
    ------
    OutputError
        If the folder's manifest or a commit in it is not coopgvf's, if the file is a link,
        a FIFO or a folder, if it does not match its manifest, or if another command still
        holds the folder with a commit pending after ``wait``.
    """
    d = Path(directory)
    deadline = time.monotonic() + wait
    while _commits(d) and busy(d):
        if time.monotonic() > deadline:
            raise OutputError(f"output directory {show(d)} is in use by another coopgvf "
                              "command; wait for it to finish")
        time.sleep(0.1)
    manifest = read_manifest(d)
    source = d
    for commit in _commits(d):
        pending = pending_commit(d, commit)
        if pending is not None:
            manifest = pending
            if safe.plain(d / commit, name):
                source = d / commit
    st = safe.entry_stat(source, name)
    if st is None:
        return d / name
    if not safe.is_plain(st):
        raise OutputError(f"{show(d / name)} is not a plain file (a link, a FIFO, a device or "
                          "a folder), so coopgvf does not read it")
    verify(source, name, manifest)
    return source / name
