"""The look shared by every field portrait: resolution, path colour, norm colour map."""

from __future__ import annotations

__all__ = ["DPI", "PATH_COLOR"]

#: Resolution of the figures :func:`field_portrait` makes and :func:`save_portrait` writes.
DPI = 150

#: Colour of the desired path in every portrait (absent from the ``viridis`` shading).
PATH_COLOR = "tab:red"

#: Colour map of the norm shading (of the ordinary field and of the non-singular one).
NORM_CMAP = "viridis"
