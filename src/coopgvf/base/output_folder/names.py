"""The names of an output folder: plain names, the layout of coopgvf's files, checked paths.

What a name or an output path must be before coopgvf writes anything: :func:`check_name` for
the name of a run or sweep (a folder under ``out/``), :func:`check_output_path` for an
``--out``, and the names coopgvf gives its own files inside a folder it manages (the manifest,
the stage and commit folders, the ``.part`` files of :func:`coopgvf.base.atomic.atomic_write`).
:class:`OutputError` is the one error of an output folder that cannot be used.
"""

from __future__ import annotations

import errno
import os
import re
import uuid
from pathlib import Path

from coopgvf.errors import CoopGVFError

__all__ = [
    "COMMIT_PREFIX",
    "ID",
    "MANIFEST_NAME",
    "OWN_NAME",
    "PART",
    "RECORD",
    "STAGE_PREFIX",
    "SUBFOLDERS",
    "OutputError",
    "check_member",
    "check_name",
    "check_output_path",
    "default_output",
    "member_problem",
    "show",
]

MANIFEST_NAME = ".coopgvf-manifest.json"
STAGE_PREFIX = ".coopgvf-stage-"
COMMIT_PREFIX = ".coopgvf-commit-"
ID = re.compile(r"[0-9a-f]{32}")
#: ``atomic_write``'s temporary files: ``.<name>.<8 characters of mkstemp>.part``.
PART = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.part")
#: The names coopgvf writes in a folder it manages (their ``.part`` leftovers are its own).
OWN_NAME = re.compile(
    r"(results|communication|sweep)\.nc|(summary|sweep)\.json|(scenario|sweep)\.toml"
    r"|sweep\.(csv|png)|animation\.(gif|mp4)|view\.html|\d+\.json"
    r"|(summary|trajectories_inertial|trajectories_moving|path_errors|coordination_errors)"
    r"\.\w+"
)


#: The folders a managed folder's files may be in (``figures/NAME``); every other listed file
#: is at the top (``NAME``).
SUBFOLDERS = ("figures",)
#: A record of a sweep's ``runs/`` as its records log names it.
RECORD = re.compile(r"\d{1,9}\.json")


class OutputError(CoopGVFError):
    """The output directory cannot be used (exists with results, not writable)."""


def member_problem(name: object) -> str | None:
    """Why ``name`` is not a name a manifest or a commit may list, or None if it may.

    A listed name is relative and inside the folder: ``NAME`` or ``figures/NAME``, where
    ``NAME`` is not empty, ``.`` or ``..``, holds no ``/``, ``\\``, NUL or other control
    character, does not start with ``.coopgvf-`` (coopgvf's own files) and has at most 255
    bytes of UTF-8.
    """
    if not isinstance(name, str) or not name:
        return "not a non-empty text"
    parts = name.split("/")
    if name.startswith("/") or len(parts) > 2 or (len(parts) == 2
                                                   and parts[0] not in SUBFOLDERS):
        return "not NAME or figures/NAME inside the folder"
    leaf = parts[-1]
    if leaf in ("", ".", "..") or "\\" in leaf or any(ord(c) < 32 or ord(c) == 127
                                                       for c in leaf):
        return "not a plain file name"
    if leaf.startswith(".coopgvf-"):
        return "one of coopgvf's own files"
    try:
        if len(leaf.encode("utf-8")) > 255:
            return "longer than 255 bytes"
    except UnicodeEncodeError:
        return "not UTF-8"
    return None


def check_member(name: object, where: str = "a manifest") -> str:
    """``name`` if :func:`member_problem` finds nothing wrong with it.

    Raises
    ------
    OutputError
        Naming the name and the rule.
    """
    problem = member_problem(name)
    if problem is not None:
        raise OutputError(f"{where} lists {show(name)}, which is {problem}")
    return str(name)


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
            f"control characters), got {show(text)}"
        )
    return text


def default_output(name: object, key: str = "name") -> Path:
    """``out/<name>``, the default output folder of a run or sweep named ``name``."""
    return Path("out") / check_name(name, key)


def show(path: object) -> str:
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
    shown = show(p)
    try:
        os.fsencode(p).decode("utf-8")
    except UnicodeDecodeError:
        raise OutputError(f"{option} {shown}: the path is not valid UTF-8 text; choose a name "
                          "made of UTF-8 characters") from None
    try:
        if p.is_symlink() and not p.exists():
            raise OutputError(f"{option} {shown} is a symbolic link to "
                              f"{show(os.readlink(p))}, which does not exist; remove the link "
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
