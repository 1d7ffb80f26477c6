"""Writing a portrait to an image file, its format named by the file's suffix."""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.figure import Figure

from coopgvf.base.atomic import atomic_write
from coopgvf.studies.portraits.checks import PortraitError
from coopgvf.studies.portraits.style import DPI

__all__ = ["output_format", "save_portrait"]


def save_portrait(fig: Figure, target: str | os.PathLike, *, dpi: float = DPI) -> Path:
    """Write ``fig`` atomically to ``target`` (format from its suffix; parents created).

    Raises
    ------
    PortraitError
        If the suffix is not a format matplotlib writes.
    """
    target = Path(target)
    fmt = output_format(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(target, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def output_format(target: Path) -> str:
    """The matplotlib format of ``target``'s suffix, or a :class:`PortraitError` listing them."""
    fmt = target.suffix.lower().lstrip(".")
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise PortraitError(
            f"cannot write {str(target)!r}: the file name must end in one of "
            f"{', '.join('.' + f for f in sorted(supported))} (e.g. .png or .pdf)"
        )
    return fmt
