"""The error a sweep raises: :class:`SweepError`."""

from __future__ import annotations

from coopgvf.errors import CoopGVFError


class SweepError(CoopGVFError):
    """A sweep file, its output directory or its cluster was refused."""
