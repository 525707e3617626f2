"""MCAP recording: one writer for the simulator, the daemon and replay.

Every stream keeps its Zenoh key as topic, ``json`` messages and a
``jsonschema`` schema; zstd chunks. Alerts are also written as ``foxglove.Log``
on the ``monitor/log`` channel so they show in Foxglove's log panel.
:class:`RotatingRecorder` starts a new file by size or age and flushes the
open chunk on a timer so that a crash loses at most ``flush_s`` (1 s) of data; it survives a failing disk.
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from ..records import Alert, Output
from .schemas import BY_LEAF

__all__ = ["Recorder", "RotatingRecorder", "record_outputs", "LOG_TOPIC", "ns"]

log = logging.getLogger("monitor.recorder")
LOG_TOPIC = "monitor/log"
LIBRARY = "vibscreen-monitor"
_LOG_LEVEL = {"warning": 3, "alarm": 4, "critical": 5}


def ns(t: float) -> int:
    """UNIX seconds → integer nanoseconds."""
    return int(round(t * 1e9))


def _log_time(t: float) -> int:
    """``ns(t)``, or ValueError (nothing written) if MCAP's uint64 nanoseconds cannot hold it."""
    if not (math.isfinite(t) and 0 <= t < 1.8e10):
        raise ValueError(f"time {t!r} s cannot be recorded (MCAP times are uint64 nanoseconds)")
    return ns(t)


class Recorder:
    """Writes one MCAP file. Use as a context manager or call :meth:`close`.

    With ``atomic``, the file is written under a temporary name in the same
    folder and renamed to ``path`` only when closed after success: a crash or an
    error never leaves a half file under the final name (:meth:`abort` drops it).
    """

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20, atomic: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.part") if atomic else None
        self._stream: BinaryIO = open(self._tmp or self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if exc_type is not None and self._tmp is not None:
            self.abort()
        else:
            self.close()

    @property
    def size(self) -> int:
        """Bytes written to the file so far."""
        return self._stream.tell()

    def _channel(self, topic: str, leaf: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            name, schema = BY_LEAF[leaf]
            sid = self._schemas.get(name)
            if sid is None:
                sid = self._schemas[name] = self._writer.register_schema(
                    name=name, encoding="jsonschema", data=json.dumps(schema).encode())
            cid = self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid)
        return cid

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0) -> None:
        """Add one JSON message; the channel's schema follows the topic's last segment."""
        leaf = topic.rsplit("/", 1)[-1]
        t = _log_time(time_s)
        self._writer.add_message(self._channel(topic, leaf), log_time=t, publish_time=t,
                                 data=data, sequence=sequence & 0xFFFFFFFF)  # MCAP's is uint32; payloads keep seq

    def write_alert(self, topic: str, alert: Alert) -> None:
        """The alert on its own channel, and as a foxglove.Log line."""
        self.write(topic, alert.time, json.dumps(alert.to_dict()).encode())
        sec = int(alert.time)
        log = {"timestamp": {"sec": sec, "nsec": int(round((alert.time - sec) * 1e9)) % 1_000_000_000},
               "level": _LOG_LEVEL[alert.level] if alert.active else 2,
               "message": alert.message, "name": alert.screen_id, "file": "", "line": 0}
        self._writer.add_message(self._channel(LOG_TOPIC, "log"), log_time=ns(alert.time),
                                 publish_time=ns(alert.time), data=json.dumps(log).encode())

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def flush(self) -> None:
        """Close the open chunk and push it to the operating system (bounds the loss on a crash)."""
        self._writer.flush()
        self._stream.flush()

    def close(self) -> None:
        if not self._stream.closed:
            try:
                self._writer.finish()
                if self._tmp is not None:
                    self._stream.flush()
                    os.fsync(self._stream.fileno())
            finally:
                self._stream.close()
            if self._tmp is not None:
                os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Atomic recorder: drop the temporary file, leave ``path`` as it was."""
        if not self._stream.closed:
            self._stream.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)

    def abandon(self) -> bool:
        """Close the file without finishing it (after a write error); it stays readable up to its last chunk.

        A file left too short to be recognised as MCAP is deleted (returns False).
        """
        try:
            self._stream.close()
        except OSError:
            pass
        try:
            if self.path.stat().st_size >= 8:
                return True
            self.path.unlink()
        except OSError:
            pass
        return False


def record_outputs(rec: Recorder | RotatingRecorder, prefix: str, outputs: Iterable[Output]) -> None:
    """Write pipeline outputs (alerts, and features: the rest) under ``<prefix>/<id>/alerts|features``."""
    for o in outputs:
        if isinstance(o, Alert):
            rec.write_alert(f"{prefix}/{o.screen_id}/alerts", o)
        else:
            rec.write(f"{prefix}/{o.screen_id}/features", o.time, json.dumps(o.to_dict()).encode())


class RotatingRecorder:
    """Recorder into ``directory`` that starts a new file past ``max_bytes`` or ``max_s``.

    It never raises an ``OSError`` (a full disk, permissions): the broken file is abandoned,
    what it lost is counted in ``dropped``, ``errors`` counts the failures, ``recording`` turns
    false and a new file is tried after a backoff (1 s, doubling to 10 s). After :meth:`close`
    nothing is written and no file is opened. Thread-safe.
    """

    BACKOFF_S = (1.0, 10.0)

    def __init__(self, directory: str | Path, max_bytes: int = 256 << 20, max_s: float = 3600.0,
                 flush_s: float = 1.0, stem: str = "vibscreen"):
        self.directory = Path(directory)
        self.max_bytes, self.max_s, self.flush_s, self.stem = max_bytes, max_s, flush_s, stem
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
            path = self.directory / f"{self.stem}-{stamp}-{len(self.files):04d}.mcap"
            self._rec = Recorder(path)
            self.files.append(path)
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

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0) -> None:
        self._do(lambda r: r.write(topic, time_s, data, sequence))

    def write_alert(self, topic: str, alert: Alert) -> None:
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
