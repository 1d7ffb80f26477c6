"""Writing one file so that it is either the old file or the complete new one.

This is the base layer's file writing (beside :mod:`coopgvf.base.output_folder`, which manages whole
folders): every single file coopgvf writes outside a run's commit goes through
:func:`atomic_write`.

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> with tempfile.TemporaryDirectory() as tmp:
...     out = atomic_write(Path(tmp) / "a.txt", lambda p: p.write_text("new"))
...     out.name, out.read_text(), sorted(q.name for q in Path(tmp).iterdir())
('a.txt', 'new', ['a.txt'])
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["atomic_write"]


def _file_mode() -> int:
    """The mode a newly created file gets under the current umask."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(target: str | os.PathLike, writer: Callable[[Path], Any]) -> Path:
    """Call ``writer(tmp_path)`` on a temporary file beside ``target``, then move it there.

    The temporary file gets the usual permissions (``mkstemp`` makes 0600 files) and is
    removed if ``writer`` fails or is interrupted, so ``target`` is either the old file or
    the complete new one. An :class:`OSError` of the writer is raised naming ``target``.
    """
    target = Path(target)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".part")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, _file_mode())
        os.replace(tmp_path, target)
    except OSError as err:  # e.g. a full disk: name the file, not its temporary name
        tmp_path.unlink(missing_ok=True)
        if err.filename is None or str(err.filename) == str(tmp_path):
            raise OSError(err.errno, err.strerror or str(err), str(target)) from err
        raise
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return target
