"""MCAP recording: one writer for the simulator, the daemon and replay.

Every stream keeps its Zenoh key as topic, ``json`` messages and a
``jsonschema`` schema; zstd chunks. Alerts are also written as ``foxglove.Log``
on the ``monitor/log`` channel so they show in Foxglove's log panel.
:class:`RotatingRecorder` starts a new file by size or age and flushes the
open chunk on a timer so that a crash loses at most ``flush_s`` of data.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from ..records import Alert, Output
from .schemas import BY_LEAF

__all__ = ["Recorder", "RotatingRecorder", "record_outputs", "LOG_TOPIC", "ns"]

LOG_TOPIC = "monitor/log"
LIBRARY = "vibscreen-monitor"
_LOG_LEVEL = {"warning": 3, "alarm": 4, "critical": 5}


def ns(t: float) -> int:
    """UNIX seconds → integer nanoseconds."""
    return int(round(t * 1e9))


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
        t = ns(time_s)
        self._writer.add_message(self._channel(topic, leaf), log_time=t, publish_time=t,
                                 data=data, sequence=sequence)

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
        """Close the open chunk and push it to disk (bounds the loss on a crash)."""
        self._writer.flush()

    def close(self) -> None:
        if not self._stream.closed:
            self._writer.finish()
            if self._tmp is not None:
                self._stream.flush()
                os.fsync(self._stream.fileno())
            self._stream.close()
            if self._tmp is not None:
                os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Atomic recorder: drop the temporary file, leave ``path`` as it was."""
        if not self._stream.closed:
            self._stream.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)


def record_outputs(rec: Recorder | RotatingRecorder, prefix: str, outputs: Iterable[Output]) -> None:
    """Write pipeline outputs (alerts, and features: the rest) under ``<prefix>/<id>/alerts|features``."""
    for o in outputs:
        if isinstance(o, Alert):
            rec.write_alert(f"{prefix}/{o.screen_id}/alerts", o)
        else:
            rec.write(f"{prefix}/{o.screen_id}/features", o.time, json.dumps(o.to_dict()).encode())


class RotatingRecorder:
    """Recorder into ``directory`` that starts a new file past ``max_bytes`` or ``max_s``."""

    def __init__(self, directory: str | Path, max_bytes: int = 256 << 20, max_s: float = 3600.0,
                 flush_s: float = 2.0, stem: str = "vibscreen"):
        self.directory = Path(directory)
        self.max_bytes, self.max_s, self.flush_s, self.stem = max_bytes, max_s, flush_s, stem
        self.files: list[Path] = []
        self._rec: Recorder | None = None
        self._opened = self._flushed = 0.0

    def _current(self) -> Recorder:
        now = time.monotonic()
        if self._rec is not None and (self._rec.size >= self.max_bytes or now - self._opened >= self.max_s):
            self._rec.close()
            self._rec = None
        if self._rec is None:
            stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
            path = self.directory / f"{self.stem}-{stamp}-{len(self.files):04d}.mcap"
            self._rec = Recorder(path)
            self.files.append(path)
            self._opened = self._flushed = now
        return self._rec

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0) -> None:
        self._current().write(topic, time_s, data, sequence)

    def write_alert(self, topic: str, alert: Alert) -> None:
        self._current().write_alert(topic, alert)

    def tick(self) -> None:
        """Call periodically: flushes the open chunk every ``flush_s`` seconds."""
        if self._rec is not None and time.monotonic() - self._flushed >= self.flush_s:
            self._rec.flush()
            self._flushed = time.monotonic()

    def close(self) -> None:
        if self._rec is not None:
            self._rec.close()
            self._rec = None
