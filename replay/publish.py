"""``python -m replay FILE --publish``: recorded blocks back onto Zenoh, paced by their own times."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import zenoh

from monitor.io.reader import RecordingReader
from monitor.live.publisher import Delivery, PacedPublisher

__all__ = ["republish"]


def republish(session: zenoh.Session, paths: Sequence[str | Path], speed: float = 1.0) -> Delivery:
    """Put every recorded CentroidBlock on its recorded key; ``speed`` × real time (0: at once)."""
    with PacedPublisher(session, speed) as out:
        for path in paths:
            for msg in RecordingReader(path):
                if msg.topic.endswith(("/centroid", "/accel")):  # what sensors publish
                    out.put(msg.topic, msg.log_time_ns / 1e9, msg.data)
    return out.delivery
