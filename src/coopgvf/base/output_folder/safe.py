"""Files below an output folder, reached without following a symbolic link anywhere.

The output folder itself is the user's choice (it may be reached through a link); every
component below it is opened with ``O_NOFOLLOW`` relative to its parent's descriptor
(``openat``-style, ``dir_fd``), so a link planted in a received folder (``sub -> ~``,
``figures -> /etc``, ``results.nc -> ~/.bashrc``) is never followed: it is reported as
:class:`LinkError` and the caller refuses the folder. A file is coopgvf's only if it is a
*plain file*: a regular file with one link (coopgvf never makes hard links, so a file with two
names was not left by it in that state, and a FIFO, a device or a folder never is).

Examples
--------
>>> import tempfile
>>> with tempfile.TemporaryDirectory() as tmp:
...     root = Path(tmp)
...     made = write_new(root, "a", b"x")
...     move(root, "a", root, "figures/a")
...     os.symlink(tmp, root / "sub")
...     found = plain(root, "figures/a"), read_bytes(root, "figures/a"), plain(root, "sub/a")
...     try:
...         entry_stat(root, "sub/figures/a")
...     except LinkError as err:
...         found += ("is a symbolic link" in str(err),)
>>> made, found
(True, (True, b'x', False, True))
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from coopgvf.base.output_folder.names import OutputError, show

__all__ = [
    "LinkError",
    "append_line",
    "digest",
    "entry_stat",
    "move",
    "plain",
    "read_bytes",
    "remove_empty_dirs",
    "unlink",
    "write_new",
]

_DIR = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
#: Opening a FIFO for reading would block until a writer comes: never wait for one.
_READ = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC


class LinkError(OutputError):
    """A component below an output folder is a symbolic link, or not a folder where one is
    needed: coopgvf does not follow it, and refuses the folder."""


def _link_error(root: Path, parts: list[str]) -> LinkError:
    where = root.joinpath(*parts)
    return LinkError(f"{show(where)} is a symbolic link or not a folder; coopgvf never follows "
                     f"a link inside a folder it reads or writes, so nothing in {show(root)} "
                     "was touched")


@contextlib.contextmanager
def parent(root: str | os.PathLike, name: str, *, create: bool = False
           ) -> Iterator[tuple[int, str]]:
    """The descriptor of the folder holding ``root/name`` and the last component of ``name``.

    Each folder below ``root`` is opened with ``O_NOFOLLOW``; with ``create`` missing ones are
    made. A missing folder (without ``create``) raises :class:`FileNotFoundError`.

    Raises
    ------
    LinkError
        If a component is a symbolic link or not a folder.
    """
    root = Path(root)
    *dirs, leaf = name.split("/")
    fd = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        for k, d in enumerate(dirs):
            if create:
                with contextlib.suppress(FileExistsError):
                    os.mkdir(d, 0o777, dir_fd=fd)
            try:
                nfd = os.open(d, _DIR, dir_fd=fd)
            except OSError as err:
                if err.errno in (errno.ELOOP, errno.ENOTDIR, errno.EMLINK):
                    raise _link_error(root, dirs[:k + 1]) from None
                raise
            os.close(fd)
            fd = nfd
        yield fd, leaf
    finally:
        os.close(fd)


def entry_stat(root: str | os.PathLike, name: str) -> os.stat_result | None:
    """``lstat`` of ``root/name`` (a link is not followed), or None if nothing is there.

    Raises
    ------
    LinkError
        If a folder on the way is a symbolic link or not a folder.
    """
    try:
        with parent(root, name) as (fd, leaf):
            return os.stat(leaf, dir_fd=fd, follow_symlinks=False)
    except FileNotFoundError:
        return None


def is_plain(st: os.stat_result | None) -> bool:
    """Whether ``st`` is a regular file."""
    return st is not None and stat.S_ISREG(st.st_mode)


def plain(root: str | os.PathLike, name: str) -> bool:
    """Whether ``root/name`` is a plain file (regular, reached without a link)."""
    try:
        return is_plain(entry_stat(root, name))
    except LinkError:
        return False


@contextlib.contextmanager
def _open_plain(root: str | os.PathLike, name: str) -> Iterator[int | None]:
    """A read descriptor of the plain file ``root/name``, or None if it is not one."""
    try:
        with parent(root, name) as (pfd, leaf):
            try:
                fd = os.open(leaf, _READ, dir_fd=pfd)
            except OSError:  # absent, a link (ELOOP), unreadable
                fd = None
    except (LinkError, FileNotFoundError, NotADirectoryError):
        fd = None
    try:
        if fd is not None and not is_plain(os.fstat(fd)):
            os.close(fd)
            fd = None
        yield fd
    finally:
        if fd is not None:
            os.close(fd)


def digest(root: str | os.PathLike, name: str) -> tuple[int, str] | None:
    """The size and SHA-256 of the plain file ``root/name``, or None if it is not one."""
    with _open_plain(root, name) as fd:
        if fd is None:
            return None
        h = hashlib.sha256()
        size = 0
        while chunk := os.read(fd, 1 << 20):
            h.update(chunk)
            size += len(chunk)
        return size, h.hexdigest()


def read_bytes(root: str | os.PathLike, name: str, limit: int = 1 << 24) -> bytes | None:
    """The bytes of the plain file ``root/name`` (None if it is not one).

    Raises
    ------
    OutputError
        If it holds more than ``limit`` bytes.
    """
    with _open_plain(root, name) as fd:
        if fd is None:
            return None
        if os.fstat(fd).st_size > limit:
            raise OutputError(f"{show(Path(root) / name)} is larger than {limit} bytes, so it "
                              "is not a file coopgvf wrote")
        chunks = []
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
        return b"".join(chunks)


def unlink(root: str | os.PathLike, name: str) -> bool:
    """Remove ``root/name`` if it is a plain file (a link on the way is not followed)."""
    try:
        with parent(root, name) as (fd, leaf):
            if is_plain(os.stat(leaf, dir_fd=fd, follow_symlinks=False)):
                os.unlink(leaf, dir_fd=fd)
                return True
    except (FileNotFoundError, LinkError):
        pass
    return False


def move(src_root: str | os.PathLike, src: str, dst_root: str | os.PathLike, dst: str) -> None:
    """Rename ``src_root/src`` to ``dst_root/dst`` (its folders made), following no link.

    The rename replaces an entry at ``dst`` itself, never what a link there points to.
    """
    with parent(src_root, src) as (sfd, sleaf), \
            parent(dst_root, dst, create=True) as (dfd, dleaf):
        os.replace(sleaf, dleaf, src_dir_fd=sfd, dst_dir_fd=dfd)


def write_new(root: str | os.PathLike, name: str, data: bytes) -> bool:
    """Create ``root/name`` holding ``data``; False if something already has that name."""
    with parent(root, name, create=True) as (pfd, leaf):
        try:
            fd = os.open(leaf, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
                         | os.O_CLOEXEC, 0o666, dir_fd=pfd)
        except FileExistsError:
            return False
        try:
            os.write(fd, data)
        finally:
            os.close(fd)
    return True


def append_line(root: str | os.PathLike, name: str, line: str) -> None:
    """Append ``line`` to the plain file ``root/name`` (created if missing) and flush it.

    Raises
    ------
    OutputError
        If ``root/name`` is a link, a hard link, a FIFO or a folder: it is not appended to.
    """
    with parent(root, name) as (pfd, leaf):
        try:
            fd = os.open(leaf, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW
                         | os.O_NONBLOCK | os.O_CLOEXEC, 0o666, dir_fd=pfd)
        except OSError as err:
            raise OutputError(f"{show(Path(root) / name)} is not a plain file coopgvf wrote "
                              f"({err.strerror or err}); it is not written to") from err
        try:
            st = os.fstat(fd)
            if not is_plain(st) or st.st_nlink != 1:
                raise OutputError(f"{show(Path(root) / name)} is not a plain file with one "
                                  "link (a hard link, a FIFO or a device); it is not written "
                                  "to")
            os.write(fd, line.encode("utf-8"))
            os.fsync(fd)
        finally:
            os.close(fd)


def remove_empty_dirs(root: str | os.PathLike, name: str) -> None:
    """Remove the folders of ``name`` below ``root`` that are empty, deepest first."""
    dirs = name.split("/")[:-1]
    while dirs:
        try:
            with parent(root, "/".join(dirs)) as (fd, leaf):
                os.rmdir(leaf, dir_fd=fd)
        except OSError:
            return
        dirs.pop()
