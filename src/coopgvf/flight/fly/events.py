"""What ``coopgvf fly`` tells of a flight: each event on stderr and in summary.json."""

from __future__ import annotations

import sys


def say(events: list[str], text: str) -> None:
    """Record ``text`` in ``events`` and print it on stderr."""
    events.append(text)
    print(f"fly: {text}", file=sys.stderr, flush=True)
