"""``python -m replay FILE --publish``: recorded blocks back onto Zenoh, paced by their own times."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import zenoh

from monitor.io.codec import block_encoding
from monitor.io.reader import RecordingError, RecordingReader
from monitor.live.publisher import Delivery, PacedPublisher

__all__ = ["republish"]


def republish(session: zenoh.Session, paths: Sequence[str | Path],
              speed: float = 1.0) -> tuple[Delivery, list[str]]:
    """Put every recorded sensor block on its recorded key, in its channel's encoding (JSON or protobuf);
    ``speed`` × real time (0: at once). Returns what was delivered, and why each file skipped was (not MCAP)."""
    skipped = []
    with PacedPublisher(session, speed) as out:
        for path in paths:
            try:
                for msg in RecordingReader(path):
                    if msg.topic.endswith(("/centroid", "/accel")):  # what sensors publish
                        out.put(msg.topic, msg.log_time_ns / 1e9, msg.data, block_encoding(msg.encoding))
            except RecordingError as exc:  # raised before its first message: the other files are published
                skipped.append(str(exc))
    if paths and len(skipped) == len(paths):  # not one is MCAP: as replay, one line
        raise RecordingError(skipped[0])
    return out.delivery, skipped
