"""The daemon's recorder: a new MCAP file by size or age, flushed on a timer, surviving a failing disk.

:class:`RotatingRecorder` flushes the open chunk every ``flush_s`` (1 s) so that a crash loses at
most that much data; any ``OSError`` abandons the file (readable up to its last chunk), is counted
and retried with backoff, and monitoring goes on. Given a :class:`~monitor.io.raw_policy.RawRing`, it
writes only the raw blocks the ring lets through and, before each alert, those the ring held of its
screen; each file then starts with a ``raw_policy`` metadata record naming the policy.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ..records import Alert
from .raw_policy import POLICY_METADATA, Message, RawRing
from .recorder import Recorder

__all__ = ["RotatingRecorder"]

log = logging.getLogger("monitor.recorder")


class RotatingRecorder:
    """Recorder into ``directory`` that starts a new file past ``max_bytes`` or ``max_s``, named
    ``<stem>-<UTC time>-<index><tag>.mcap`` (so that sorting the names puts them in time order; ``tag``:
    which worker of ``--workers N`` wrote it, e.g. ``-w1of2``).

    It never raises an ``OSError`` (a full disk, permissions): the broken file is abandoned,
    what it lost is counted in ``dropped``, ``errors`` counts the failures, ``recording`` turns
    false and a new file is tried after a backoff (1 s, doubling to 10 s). After :meth:`close`
    nothing is written and no file is opened. Thread-safe.
    """

    BACKOFF_S = (1.0, 10.0)

    def __init__(self, directory: str | Path, max_bytes: int = 256 << 20, max_s: float = 3600.0,
                 flush_s: float = 1.0, stem: str = "vibscreen", tag: str = "", raw: RawRing | None = None):
        self.directory, self.raw = Path(directory), raw  # raw None: every raw block is written
        self.max_bytes, self.max_s, self.flush_s, self.stem, self.tag = max_bytes, max_s, flush_s, stem, tag
        self.files: list[Path] = []
        self._rec: Recorder | None = None
        self._opened = self._flushed = 0.0
        self._lock = threading.Lock()
        self._closed = False
        self.recording = True  # false from a failure until data reaches the disk again
        self.errors = self.dropped = self.refused = 0
        self.last_error = ""
        self._pending = 0  # messages not yet flushed to disk: lost if the file breaks
        self._retry_at, self._backoff = 0.0, self.BACKOFF_S[0]

    def _current(self) -> Recorder:
        now = time.monotonic()
        if self._rec is not None and (self._rec.size >= self.max_bytes or now - self._opened >= self.max_s):
            self._rec.close()
            self._rec, self._pending = None, 0
        if self._rec is None:
            stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
            path = self.directory / f"{self.stem}-{stamp}-{len(self.files):04d}{self.tag}.mcap"
            self._rec = Recorder(path)
            self.files.append(path)
            if self.raw is not None:
                self._rec.metadata(POLICY_METADATA, self.raw.describe())
            self._opened = self._flushed = now
        return self._rec

    def _do(self, action: Callable[[Recorder], None], messages: int = 1) -> None:
        with self._lock:
            if self._closed or (not self.recording and time.monotonic() < self._retry_at):
                self.dropped += messages
                return
            try:
                action(self._current())
                self._pending += messages
            except OSError as exc:
                self._failed(exc, messages)
            except ValueError as exc:  # a time MCAP cannot hold: refused before anything was written
                self.dropped += messages
                self.refused += 1
                if self.refused % 100 == 1:
                    log.error("not recorded (%d so far, logged every 100th): %s", self.refused, exc)

    def _failed(self, exc: OSError, messages: int) -> None:
        self.errors += 1
        self.dropped += messages + self._pending
        self.last_error = f"{exc.strerror or exc} ({self.directory})"
        if self.recording or self.errors % 100 == 0:
            log.error("recording failed (%d failures, %d messages lost): %s; retrying in %.0f s", self.errors,
                      self.dropped, self.last_error, self._backoff)
        self.recording, self._pending = False, 0
        self._retry_at = time.monotonic() + self._backoff
        self._backoff = min(2 * self._backoff, self.BACKOFF_S[1])
        rec, self._rec = self._rec, None
        if rec is not None and not rec.abandon():
            self.files.remove(rec.path)

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0, encoding: str = "json") -> None:
        if self.raw is not None:
            with self._lock:
                if not self.raw.route((topic, time_s, data, sequence, encoding)):
                    return  # held in the ring
        self._do(lambda r: r.write(topic, time_s, data, sequence, encoding))

    def write_alert(self, topic: str, alert: Alert) -> None:
        """The alert; first, with a ring, the raw blocks it held of the alert's screen."""
        if self.raw is not None:
            with self._lock:
                held = self.raw.on_alert(alert.screen_id, alert.time)
            if held:
                self._do(lambda r: _write_all(r, held), len(held))
        self._do(lambda r: r.write_alert(topic, alert), 2)

    def tick(self) -> None:
        """Call often: flushes the open chunk every ``flush_s`` seconds (a crash loses at most that)."""
        with self._lock:
            rec = self._rec
            if rec is None or self._closed or time.monotonic() - self._flushed < self.flush_s:
                return
            try:
                rec.flush()
            except OSError as exc:
                self._failed(exc, 0)
                return
            self._pending, self._flushed = 0, time.monotonic()
            if not self.recording:  # only data on disk proves the disk works again
                self.recording, self._backoff = True, self.BACKOFF_S[0]
                log.warning("recording works again, into %s (%d messages were lost)", rec.path, self.dropped)

    def close(self) -> None:
        """Finish the open file; later writes are dropped and counted, never opening a file."""
        with self._lock:
            self._closed = True
            rec, self._rec = self._rec, None
            if rec is None:
                return
            try:
                rec.close()
            except OSError as exc:
                self._rec = rec
                self._failed(exc, 0)


def _write_all(rec: Recorder, messages: list[Message]) -> None:
    for m in messages:
        rec.write(*m)
