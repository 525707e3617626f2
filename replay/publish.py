"""``python -m replay FILE --publish``: recorded blocks back onto Zenoh, paced by their own times."""

from __future__ import annotations

import time

import zenoh

from monitor.publisher import linger
from monitor.recording import RecordingReader


def republish(session: zenoh.Session, paths: list, speed: float = 1.0) -> int:
    """Put every recorded CentroidBlock on its recorded key; ``speed`` × real time (0: at once)."""
    pubs: dict[str, zenoh.Publisher] = {}
    start_wall = first = None
    n = 0
    try:
        for path in paths:
            for msg in RecordingReader(path):
                if not msg.topic.endswith("/centroid"):
                    continue
                t = msg.log_time_ns / 1e9
                if first is None:
                    first, start_wall = t, time.monotonic()
                if speed > 0:
                    delay = start_wall + (t - first) / speed - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                pub = pubs.get(msg.topic)
                if pub is None:
                    pub = pubs[msg.topic] = session.declare_publisher(
                        msg.topic, encoding=zenoh.Encoding.APPLICATION_JSON,
                        congestion_control=zenoh.CongestionControl.BLOCK)
                pub.put(msg.data)
                n += 1
    finally:
        linger()
        for p in pubs.values():
            p.undeclare()
    return n
