"""The readers' way into an output folder: a commit left half done is finished before reading.

:func:`settle` is what a command that only reads a folder (``plot``'s data, ``view``,
``animate``, ``export``) does first: if a killed command left a committed stage whose files
were not all moved, the moves are finished (under the folder's lock), so that what is read is
one run, never a mix.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from coopgvf.base.output_folder.commit import recover
from coopgvf.base.output_folder.lock import FolderLock
from coopgvf.base.output_folder.names import COMMIT_PREFIX, OutputError

__all__ = ["settle"]


def _pending(directory: Path) -> bool:
    try:
        return any(p.name.startswith(COMMIT_PREFIX) for p in directory.iterdir())
    except OSError:
        return False


def settle(directory: str | os.PathLike, *, wait: float = 60.0) -> None:
    """Before reading ``directory``: finish a commit that a killed command left half done.

    A commit that another process is making now is waited for (up to ``wait`` seconds).
    Nothing happens in a folder without a pending commit, or one that cannot be locked
    (read-only).

    Raises
    ------
    OutputError
        If another command still holds the folder with a commit pending after ``wait``.
    """
    d = Path(directory)
    deadline = time.monotonic() + wait
    while _pending(d):
        if FolderLock.held(d):
            recover(d)
            return
        try:
            with FolderLock(d):
                recover(d)
            return
        except OutputError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
        except OSError:  # read-only: read what is there
            return
