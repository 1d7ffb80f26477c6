"""The progress bar over the runs of a sweep (rich, on stderr)."""

from __future__ import annotations


def progress_bar(total: int, done: int, enabled: bool):
    """A rich progress bar over ``total`` runs (``done`` already) and its task, or
    ``(None, None)`` when not ``enabled``."""
    if not enabled:
        return None, None
    from coopgvf.outputs.presentation import progress_bar

    bar = progress_bar("runs", "failed {task.fields[failed]}", count=True, remaining=True)
    task = bar.add_task("runs", total=total, completed=done, failed=0)
    return bar, task
