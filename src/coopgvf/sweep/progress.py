"""The progress bar over the runs of a sweep (rich, on stderr)."""

from __future__ import annotations


def progress_bar(total: int, done: int, enabled: bool):
    """A rich progress bar over ``total`` runs (``done`` already) and its task, or
    ``(None, None)`` when not ``enabled``."""
    if not enabled:
        return None, None
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    task = bar.add_task("runs", total=total, completed=done, failed=0)
    return bar, task
