"""SIGTERM handled like SIGINT: what ``timeout``, ``kill``, batch schedulers and containers send.

While :func:`terminate_as_interrupt` is active, SIGTERM raises :class:`Terminated`, a
:class:`KeyboardInterrupt`, so every place that stops cleanly on Ctrl-C (a run writing its
partial results, a sweep cancelling its runs) does the same on SIGTERM; the command then
exits with 143 (128 + 15) instead of 130.

Examples
--------
>>> import os, signal, time
>>> with terminate_as_interrupt():
...     try:
...         os.kill(os.getpid(), signal.SIGTERM)
...         time.sleep(5)
...     except Terminated:
...         print("stopped by", signal.Signals(received()).name)
stopped by SIGTERM
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

__all__ = ["EXIT_TERMINATED", "Terminated", "received", "terminate_as_interrupt"]

#: The exit code of a command stopped by SIGTERM.
EXIT_TERMINATED = 128 + signal.SIGTERM

_received: list[int] = []


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM while :func:`terminate_as_interrupt` is active."""


def received() -> int | None:
    """The signal that stopped the current command (``SIGINT`` or ``SIGTERM``), or None."""
    return _received[-1] if _received else None


def note(signum: int) -> None:
    """Record that ``signum`` asked the command to stop (for its exit code and message)."""
    _received.append(int(signum))


def _raise(signum, frame):
    note(signum)
    raise Terminated


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` inside the block (unless SIGTERM is ignored).

    Nothing is changed outside the main thread or where SIGTERM is not at its default.
    """
    _received.clear()
    previous = None
    with contextlib.suppress(ValueError):  # not the main thread
        if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            previous = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
