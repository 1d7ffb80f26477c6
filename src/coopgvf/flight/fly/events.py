"""What ``coopgvf fly`` tells of a flight: each event on stderr and in summary.json.

The events are bounded (:data:`MAX_EVENTS`): what is said beyond is counted, not kept, so a
flight's records never grow with what arrives on the link (the gate's reports are also
rate-limited, :class:`~coopgvf.flight.gate.Tally`).
"""

from __future__ import annotations

import sys

#: Events kept (and printed) by one flight; the later ones are counted.
MAX_EVENTS = 500


class Events(list):
    """The events of a flight, at most :data:`MAX_EVENTS`; ``not_listed`` counts the rest."""

    not_listed: int = 0


def say(events: list[str], text: str) -> None:
    """Record ``text`` in ``events`` and print it on stderr (only counted once ``events``,
    an :class:`Events`, is full)."""
    if isinstance(events, Events) and len(events) >= MAX_EVENTS:
        events.not_listed += 1
        return
    events.append(text)
    print(f"fly: {text}", file=sys.stderr, flush=True)
