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

__all__ = [
    "EXIT_TERMINATED",
    "Terminated",
    "deferred",
    "raise_terminated",
    "received",
    "terminate_as_interrupt",
]

#: The exit code of a command stopped by SIGTERM.
EXIT_TERMINATED = 128 + signal.SIGTERM

_received: list[int] = []


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM while :func:`terminate_as_interrupt` is active."""


def received() -> int | None:
    """The signal that stopped the current command (``SIGINT`` or ``SIGTERM``), or None."""
    return _received[-1] if _received else None


def count() -> int:
    """How many stop signals were noted so far (to tell the new ones from earlier ones)."""
    return len(_received)


def note(signum: int) -> None:
    """Record that ``signum`` asked the command to stop (for its exit code and message)."""
    _received.append(int(signum))


def raise_terminated(signum, frame):
    """The SIGTERM handler of :func:`terminate_as_interrupt`: note the signal, raise
    :class:`Terminated` (a handler that replaces it for a while restores it by this name)."""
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
            previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A first SIGINT or SIGTERM inside the block is noted and raised when the block ends.

    For work that an exception must not cut in the middle (starting a Dask cluster, whose
    half-started processes would otherwise be reported at exit, or swallow the signal): the
    signal is raised after it, as :class:`KeyboardInterrupt` or :class:`Terminated`. A
    second signal is raised at once. Only signals with coopgvf's usual handlers are deferred.
    """
    pending: list[int] = []

    def hold(signum, frame):
        note(signum)
        pending.append(signum)
        if len(pending) > 1:
            raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    previous = {}
    for signum, usual in ((signal.SIGINT, signal.default_int_handler),
                          (signal.SIGTERM, raise_terminated)):
        with contextlib.suppress(ValueError):  # not the main thread
            if signal.getsignal(signum) is usual:
                previous[signum] = signal.signal(signum, hold)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if pending:
        raise Terminated if pending[0] == signal.SIGTERM else KeyboardInterrupt
