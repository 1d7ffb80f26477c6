"""The options of ``coopgvf fly``: what it is asked to do."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass
class FlyOptions:
    """What ``coopgvf fly`` is asked to do (the command line's options)."""

    urls: tuple[str, ...]
    engage: bool = False
    agents: tuple[int, ...] | None = None
    duration: float | None = None
    telemetry_timeout: float = 1.0
    wait: float = 10.0
    out: Path | None = None
    force: bool = False
    source_system: int = 255
    source_component: int = 190
    signing_key: Path | None = None  # MAVLink 2 signing: the key file (flight.signing)
    foxglove: str | None = None  # [HOST:]PORT: the flight streamed live (flight.live)

