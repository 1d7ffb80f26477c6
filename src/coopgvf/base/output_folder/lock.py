"""The lock of an output folder: one command at a time writes into it.

A command that writes into a folder holds an exclusive :func:`fcntl.flock` on the folder itself
(released by the kernel when the process ends, however it ends; no lock file is left), and a
second command is refused. Within a process the lock is re-entrant; :func:`release_all` ends a
command's locks, however the command ended.
"""

from __future__ import annotations

import os
from pathlib import Path

from coopgvf.base.output_folder.names import OutputError, show

__all__ = ["FolderLock", "busy", "release", "release_all"]

_HELD: dict[str, FolderLock] = {}


class FolderLock:
    """An exclusive lock on a folder (``flock`` on the folder), re-entrant in a process.

    Raises
    ------
    OutputError
        On entering, if another process holds the lock.
    """

    def __init__(self, directory: str | os.PathLike):
        self.directory = Path(directory)
        self._fd: int | None = None
        self._depth = 0

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def _key(self) -> str:
        return os.path.realpath(self.directory)

    def acquire(self) -> None:
        import fcntl

        held = _HELD.get(self._key())
        if held is not None and held is not self:
            held._depth += 1
            self._fd, self._depth = -1, 1  # borrowed
            return
        if self._fd is not None:
            self._depth += 1
            return
        self.directory.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.directory, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputError(
                f"output directory {show(self.directory)} is in use by another coopgvf "
                "command; wait for it to finish or choose another --out"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        self._fd, self._depth = fd, 1
        _HELD[self._key()] = self

    def release(self) -> None:
        if self._fd is None:
            return
        if self._fd == -1:  # borrowed from the holder
            holder = _HELD.get(self._key())
            self._fd, self._depth = None, 0
            if holder is not None:
                holder.release()
            return
        self._depth -= 1
        if self._depth > 0:
            return
        _HELD.pop(self._key(), None)
        os.close(self._fd)
        self._fd = None

    @staticmethod
    def held(directory: str | os.PathLike) -> bool:
        """Whether this process holds the lock of ``directory``."""
        return os.path.realpath(directory) in _HELD


def busy(directory: str | os.PathLike) -> bool:
    """Whether another process holds the lock of ``directory`` (checked without writing)."""
    import fcntl

    if FolderLock.held(directory):
        return False
    try:
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)  # closing releases the shared lock
    return False


def release(directory: str | os.PathLike) -> None:
    """Release this process's lock of ``directory`` entirely (if it holds it)."""
    held = _HELD.pop(os.path.realpath(directory), None)
    if held is not None and held._fd is not None and held._fd >= 0:
        os.close(held._fd)
        held._fd, held._depth = None, 0


def release_all() -> None:
    """Release every folder lock this process holds (a command's end, however it ended)."""
    for key in list(_HELD):
        release(key)
