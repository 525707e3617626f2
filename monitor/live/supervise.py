"""Keeping the monitor's worker alive and its recorder's failures visible (used by :mod:`.daemon`)."""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from ..constants import MONITOR_ID, AlertKind, Level
from ..io.rotating import RotatingRecorder
from ..records import Alert
from .options import Counters

__all__ = ["MONITOR_ID", "RecorderWatch", "watchdog", "discard_backlog", "counters_reply", "data_age", "log_stopped",
           "worker_error"]

log = logging.getLogger("monitor.daemon")


class RecorderWatch:
    """Flushes the recorder on time; an alert when recording stops, its clear when it works again."""

    def __init__(self, recorder: RotatingRecorder):
        self.recorder, self.ok = recorder, True

    def check(self) -> list[Alert]:
        rec = self.recorder
        rec.tick()
        if rec.recording == self.ok:
            return []
        self.ok = rec.recording
        msg = (f"recording works again ({rec.dropped} messages lost); monitoring went on" if rec.recording else
               f"recording failed: {rec.last_error}; monitoring goes on, retrying")
        return [Alert(MONITOR_ID, time.time(), AlertKind.RECORDER_FAILED, Level.ALARM, not rec.recording,
                      None, None, None, msg)]


def watchdog(stop: threading.Event, alive: Callable[[], bool], restart: Callable[[], None]) -> None:
    """Until ``stop``: every 0.5 s, ``restart()`` the worker if it is not ``alive()``."""
    while not stop.wait(0.5):
        if not alive():
            restart()


def discard_backlog(q: queue.Queue[Any]) -> int:
    """Empty ``q`` (marking each item done); returns how many items it held."""
    n = 0
    while True:
        try:
            q.get_nowait()
        except queue.Empty:
            return n
        n += 1
        q.task_done()


def worker_error(c: Counters) -> None:
    """Count an exception in the worker loop; log it with its traceback every 100th time."""
    c.worker_errors += 1
    if c.worker_errors % 100 == 1:
        log.exception("worker error %d (logged every 100th)", c.worker_errors)


def counters_reply(c: Counters, rejected: Mapping[str, int], rec: RotatingRecorder | None) -> dict[str, object]:
    """The status reply's ``monitor`` object: the daemon's counters, its worker's and recorder's health."""
    return {"received": c.received, "accepted": c.accepted, "dropped_queue_full": c.dropped_queue_full,
            "callback_errors": c.callback_errors, "worker_errors": c.worker_errors, "sink_errors": c.sink_errors,
            "published": dict(c.published), "rejected": dict(rejected),
            "worker_last_run": round(c.worker_last_run, 3), "worker_restarts": c.worker_restarts,
            "largest_batch": c.largest_batch,
            "recording": bool(rec and rec.recording), "recorder_errors": rec.errors if rec else 0,
            "recorder_dropped": rec.dropped if rec else 0, "raw_ring": raw_ring_reply(rec)}


def raw_ring_reply(rec: RotatingRecorder | None) -> dict[str, object] | None:
    """The status reply's ``raw_ring``: what the ring of the screens outside ``--record-raw`` holds (null without)."""
    ring = rec.raw if rec else None
    if ring is None:
        return None
    return {"continuous": ring.label, "ring_s": ring.ring_s, "held_bytes": ring.held_bytes,
            "flushed": ring.flushed, "dropped": ring.dropped}


def data_age(last_arrival: dict[str, float], screen_id: str) -> dict[str, float | None]:
    """The status reply's ``data_age_s``: seconds since the monitor accepted this screen's last block,
    by its own monotonic clock (whatever the sensor's clock says); null before the first."""
    last = last_arrival.get(screen_id)
    return {"data_age_s": None if last is None else round(time.monotonic() - last, 3)}


def log_stopped(c: Counters, rejected: Mapping[str, int], drain_s: float) -> None:
    """The daemon's last log line: what it received, accepted, refused, dropped and left unprocessed."""
    log.log(logging.WARNING if c.dropped_at_stop else logging.INFO, "stopped: %d blocks received, %d accepted, "
            "%d rejected %s, %d dropped (queue full), %d not processed (still queued after %.0f s)", c.received,
            c.accepted, sum(rejected.values()), dict(rejected), c.dropped_queue_full, c.dropped_at_stop, drain_s)
