"""The folders coopgvf writes into: plain names, checked paths, a lock, a manifest, commits.

A command that writes into a folder (a run's or a sweep's ``--out``) holds an exclusive
:func:`fcntl.flock` on the folder itself (released by the kernel when the process ends,
however it ends; no lock file is left), and a second command is refused. A folder coopgvf
manages holds, besides the results:

``.coopgvf-manifest.json``
    What coopgvf wrote there: every file with its size and SHA-256, the run id. It is the
    only proof coopgvf accepts that a file is its own: ``--force`` replaces or removes a file
    only if the manifest lists it with the same contents.
``.coopgvf-stage-<id>/``
    The files of a run being written. Nothing in the folder changes while a run computes and
    writes; a folder left by a killed command is removed by the next one.
``.coopgvf-commit-<id>/``
    The same folder once complete: renaming the stage to this name (one atomic step) commits
    the run. The files are then moved into place and the manifest last; a command killed in
    between leaves this folder, and the next command (or reader) finishes the moves. So the
    folder is always exactly the previous run or exactly the new one.

Examples
--------
>>> check_name("paper-2d")
'paper-2d'
>>> check_name("../x")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
coopgvf.base.output_folder.OutputError: name: must be a plain file name (...), got '../x'
>>> import tempfile
>>> with tempfile.TemporaryDirectory() as tmp:
...     with FolderLock(tmp):
...         commit = Commit(tmp)
...         _ = commit.path("a.txt").write_text("new")
...         written = commit.commit()
...     sorted(read_manifest(tmp).files), [p.name for p in written]
(['a.txt'], ['a.txt'])
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import json
import os
import re
import shutil
import time
import uuid
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from coopgvf.errors import CoopGVFError

__all__ = [
    "MANIFEST_NAME",
    "Commit",
    "FolderLock",
    "Manifest",
    "OutputError",
    "check_name",
    "check_output_path",
    "check_replaceable",
    "claim_folder",
    "default_output",
    "file_digest",
    "is_managed",
    "read_manifest",
    "recover",
    "release",
    "release_all",
    "settle",
    "verify",
    "write_managed",
]

MANIFEST_NAME = ".coopgvf-manifest.json"
_STAGE = ".coopgvf-stage-"
_COMMIT = ".coopgvf-commit-"
_ID = re.compile(r"[0-9a-f]{32}")
#: ``atomic_write``'s temporary files: ``.<name>.<8 characters of mkstemp>.part``.
_PART = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.part")
#: The names coopgvf writes in a folder it manages (their ``.part`` leftovers are its own).
_OWN_NAME = re.compile(
    r"(results|communication|sweep)\.nc|(summary|sweep)\.json|(scenario|sweep)\.toml"
    r"|sweep\.(csv|png)|animation\.(gif|mp4)|view\.html|\d+\.json"
    r"|(summary|trajectories_inertial|trajectories_moving|path_errors|coordination_errors)"
    r"\.\w+"
)


class OutputError(CoopGVFError):
    """The output directory cannot be used (exists with results, not writable)."""


# -- names and paths -----------------------------------------------------------------------------
def check_name(value: object, key: str = "name") -> str:
    """``value`` if it is a plain file name fit to be a folder under ``out/``.

    Refused: empty, ``.`` and ``..``, any ``/`` or ``\\``, a leading ``.`` (hidden, and
    coopgvf's own files start so), control characters (newlines, NUL), surrounding spaces,
    more than 200 characters.

    Raises
    ------
    OutputError
        Naming ``key``, the rule and the value.
    """
    text = str(value)
    bad = (
        not text
        or text != text.strip()
        or text.startswith(".")
        or any(c in text for c in "/\\")
        or any(ord(c) < 32 or ord(c) == 127 for c in text)
        or len(text) > 200
    )
    if bad:
        raise OutputError(
            f"{key}: must be a plain file name (no path separator, no leading '.', no "
            f"control characters), got {_show(text)}"
        )
    return text


def default_output(name: object, key: str = "name") -> Path:
    """``out/<name>``, the default output folder of a run or sweep named ``name``."""
    return Path("out") / check_name(name, key)


def _show(path: object) -> str:
    """A path or name as one printable, quoted token (non-UTF-8 bytes as escapes)."""
    text = os.fsdecode(path) if isinstance(path, bytes) else str(path)
    shown = []
    for c in text:
        if 0xDC80 <= ord(c) <= 0xDCFF:  # a byte that is not UTF-8 (surrogateescape)
            shown.append(f"\\x{ord(c) - 0xDC00:02x}")
        elif c == "'" or not c.isprintable():
            shown.append(repr(c)[1:-1] if c != "'" else "\\'")
        else:
            shown.append(c)
    return "'" + "".join(shown) + "'"


def check_output_path(path: str | os.PathLike, *, option: str = "--out",
                      kind: str = "directory") -> Path:
    """Check, before anything is computed, that ``path`` can be written; returns it.

    ``kind`` is ``"directory"`` (a run's or sweep's folder, created if missing) or
    ``"file"`` (an image, a video or a page). Nothing is created: the path must be UTF-8
    text (NetCDF needs it), must not be a dangling symbolic link, and a probe file must be
    creatable (and is removed at once) in the folder, or in its nearest existing parent.

    Raises
    ------
    OutputError
        One line naming ``option``, the path and the reason.
    """
    p = Path(path)
    shown = _show(p)
    try:
        os.fsencode(p).decode("utf-8")
    except UnicodeDecodeError:
        raise OutputError(f"{option} {shown}: the path is not valid UTF-8 text; choose a name "
                          "made of UTF-8 characters") from None
    try:
        if p.is_symlink() and not p.exists():
            raise OutputError(f"{option} {shown} is a symbolic link to "
                              f"{_show(os.readlink(p))}, which does not exist; remove the link "
                              "or choose another path")
        if kind == "directory" and p.exists() and not p.is_dir():
            raise OutputError(f"output path {shown} exists and is not a directory")
        if kind == "directory" and p.is_dir():
            try:
                os.listdir(p)
            except OSError as err:
                raise OutputError(f"output directory {shown} cannot be used: "
                                  f"{_reason(err)}") from err
        if kind == "file" and p.is_dir():
            raise OutputError(f"{option} {shown} is a directory; give a file name")
        folder = p if kind == "directory" else (p.parent if str(p.parent) else Path("."))
        while not os.path.lexists(folder) and folder != folder.parent:
            folder = folder.parent  # created later: probe the nearest folder that exists
        if not folder.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR))
        probe = folder / f".coopgvf-probe-{uuid.uuid4().hex}"
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        probe.unlink()
    except OutputError:
        raise
    except OSError as err:
        what = "output directory" if kind == "directory" else option
        raise OutputError(f"{what} {shown} is not writable: {_reason(err)}") from err
    return p


def _reason(err: OSError) -> str:
    if err.errno == errno.EEXIST:
        return "a file or link that is not a directory is in the way"
    return err.strerror or str(err)


# -- the lock ------------------------------------------------------------------------------------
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
                f"output directory {_show(self.directory)} is in use by another coopgvf "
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


# -- the manifest --------------------------------------------------------------------------------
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
            raise OutputError(f"{_show(path)} cannot be read ({type(err).__name__}: {err}); "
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


def _entry(path: Path) -> dict[str, Any]:
    return {"size": path.stat().st_size, "sha256": file_digest(path)}


def _matches(path: Path, entry: Mapping[str, Any] | None) -> bool:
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
    if entry is not None and not _matches(Path(directory) / name, entry):
        raise OutputError(
            f"{_show(Path(directory) / name)} is not the file coopgvf wrote there (its size or "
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
                f"{_show(path)} was not written by coopgvf (no manifest of this folder lists "
                "it), so it is not replaced; move it away or choose another --out"
            )
        if not _matches(path, entry):
            raise OutputError(
                f"{_show(path)} was changed after coopgvf wrote it, so it is not replaced; "
                "move it away or choose another --out"
            )


# -- commits -------------------------------------------------------------------------------------
def _fsync_dir(directory: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class Commit:
    """The files of one change to a managed folder, staged and then switched in together.

    The caller holds the folder's :class:`FolderLock`. Files are written at
    :meth:`path` (inside the stage folder), then :meth:`commit` makes them the folder's:
    ``keep`` entries of the old manifest stay listed (the files are not touched); every
    other entry of the old manifest is replaced by a new file of that name or removed (if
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
        self.stage = self.directory / f"{_STAGE}{self._id}"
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
            raise OutputError(f"cannot write {_show(final)}: {reason}; "
                              f"{self._nothing_kept()}") from err

    def _nothing_kept(self) -> str:
        before = "the earlier run" if self.old is not None else "what it held before"
        return f"nothing of this run was kept and {_show(self.directory)} holds {before}"

    def names(self) -> list[str]:
        """The files staged so far, relative to the folder."""
        return sorted(p.relative_to(self.stage).as_posix() for p in self.stage.rglob("*")
                      if p.is_file() and not _PART.fullmatch(p.name))

    def commit(self) -> list[Path]:
        """Switch the staged files in (see the class); returns their final paths."""
        names = self.names()
        try:
            files = {}
            for name in names:
                p = self.stage / name
                with open(p, "rb+") as f:
                    os.fsync(f.fileno())
                files[name] = _entry(p)
            old = self.old.files if self.old is not None else {}
            keep = {n: e for n, e in old.items() if self.keep(n) and n not in files}
            replaces = {n: e for n, e in old.items() if n not in keep}
            manifest = Manifest(self.run_id, self.kind, {**keep, **files}, replaces)
            (self.stage / MANIFEST_NAME).write_text(manifest.to_json(), encoding="utf-8")
            _fsync_dir(self.stage)
            done = self.directory / f"{_COMMIT}{self._id}"
            os.rename(self.stage, done)  # the commit: from here on the new run is the folder's
        except OSError as err:
            self.abort()
            raise OutputError(f"cannot commit the files in {_show(self.directory)}: "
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
            if name not in manifest.files and _matches(directory / name, entry):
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
        if p.name.startswith(_COMMIT) and _ID.fullmatch(p.name[len(_COMMIT):]) and p.is_dir():
            _roll_forward(d, p)
    for p in entries:
        if p.name.startswith(_STAGE) and _ID.fullmatch(p.name[len(_STAGE):]) and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
    for folder in (d, d / "figures", d / "runs"):
        if not folder.is_dir() or folder.is_symlink():
            continue
        for p in folder.iterdir():
            m = _PART.fullmatch(p.name)
            if m and _OWN_NAME.fullmatch(m.group("name")) and p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)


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


def _pending(directory: Path) -> bool:
    try:
        return any(p.name.startswith(_COMMIT) for p in directory.iterdir())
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
            raise OutputError(f"cannot write {_show(target)}: {err.strerror or err}") from err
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
