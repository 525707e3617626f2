"""MCAP recording: one writer for the simulator, the daemon and replay.

Every stream keeps its Zenoh key as topic, ``json`` messages and a
``jsonschema`` schema, or for protobuf CentroidBlocks ``protobuf`` messages and
a ``protobuf`` schema (a FileDescriptorSet, as Foxglove reads it); zstd chunks. Alerts are also written as ``foxglove.Log``
on the ``monitor/log`` channel so they show in Foxglove's log panel.
:class:`~monitor.io.rotating.RotatingRecorder` (the daemon's) starts a new file
by size or age, flushes on a timer and survives a failing disk.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO, Protocol

from mcap.writer import CompressionType, Writer

from ..records import Alert, CentroidBlock, Output
from .contract import encode_block_f32
from .schemas import BY_LEAF, PROTOBUF_BY_LEAF, SCHEMA_ENCODING, schema_data

__all__ = ["Recorder", "Writes", "record_outputs", "record_fused", "log_entry", "LOG_TOPIC", "ns"]

LOG_TOPIC = "monitor/log"
LIBRARY = "vibscreen-monitor"
_LOG_LEVEL = {"warning": 3, "alarm": 4, "critical": 5}


def ns(t: float) -> int:
    """UNIX seconds → integer nanoseconds."""
    return int(round(t * 1e9))


def log_entry(alert: Alert) -> dict[str, object]:
    """The alert as a ``foxglove.Log`` message (what ``monitor/log`` carries, recorded and live)."""
    sec = int(alert.time)
    return {"timestamp": {"sec": sec, "nsec": int(round((alert.time - sec) * 1e9)) % 1_000_000_000},
            "level": _LOG_LEVEL[alert.level] if alert.active else 2,
            "message": alert.message, "name": alert.screen_id, "file": "", "line": 0}


def _log_time(t: float) -> int:
    """``ns(t)``, or ValueError (nothing written) if MCAP's uint64 nanoseconds cannot hold it."""
    if not (math.isfinite(t) and 0 <= t < 1.8e10):
        raise ValueError(f"time {t!r} s cannot be recorded (MCAP times are uint64 nanoseconds)")
    return ns(t)


class Writes(Protocol):
    """What :func:`record_outputs` needs: a :class:`Recorder` or a rotating one."""

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0, encoding: str = "json") -> None: ...

    def write_alert(self, topic: str, alert: Alert) -> None: ...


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
        self._schemas: dict[tuple[str, str], int] = {}  # (name, encoding): schema id
        self._channels: dict[tuple[str, str], int] = {}  # (topic, message encoding): channel id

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

    def _channel(self, topic: str, leaf: str, encoding: str = "json") -> int:
        cid = self._channels.get((topic, encoding))
        if cid is None:
            name, schema = BY_LEAF[leaf] if encoding == "json" else PROTOBUF_BY_LEAF[leaf]
            sid = self._schemas.get((name, encoding))
            if sid is None:
                sid = self._schemas[(name, encoding)] = self._writer.register_schema(
                    name=name, encoding=SCHEMA_ENCODING[encoding], data=schema_data(schema))
            cid = self._channels[(topic, encoding)] = self._writer.register_channel(
                topic=topic, message_encoding=encoding, schema_id=sid)
        return cid

    def write(self, topic: str, time_s: float, data: bytes, sequence: int = 0, encoding: str = "json") -> None:
        """Add one message (``encoding``: ``json``, or ``protobuf`` for a CentroidBlock); the channel's
        schema follows the topic's last segment and the encoding (a topic can have one channel of each)."""
        leaf = topic.rsplit("/", 1)[-1]
        t = _log_time(time_s)
        self._writer.add_message(self._channel(topic, leaf, encoding), log_time=t, publish_time=t,
                                 data=data, sequence=sequence & 0xFFFFFFFF)  # MCAP's is uint32; payloads keep seq

    def write_alert(self, topic: str, alert: Alert) -> None:
        """The alert on its own channel, and as a foxglove.Log line."""
        self.write(topic, alert.time, json.dumps(alert.to_dict()).encode())
        self._writer.add_message(self._channel(LOG_TOPIC, "log"), log_time=ns(alert.time),
                                 publish_time=ns(alert.time), data=json.dumps(log_entry(alert)).encode())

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


def record_outputs(rec: Writes, prefix: str, outputs: Iterable[Output]) -> None:
    """Write pipeline outputs (alerts, and features: the rest) under ``<prefix>/<id>/alerts|features``."""
    for o in outputs:
        if isinstance(o, Alert):
            rec.write_alert(f"{prefix}/{o.screen_id}/alerts", o)
        else:
            rec.write(f"{prefix}/{o.screen_id}/features", o.time, json.dumps(o.to_dict()).encode())


def record_fused(rec: Writes, prefix: str, block: CentroidBlock) -> None:
    """An AccelBlock's fusion under ``<prefix>/<id>/fused`` (a CentroidBlock: replay and plots show it;
    replay analyses the ``/accel`` channel it came from, never this one)."""
    rec.write(f"{prefix}/{block.screen_id}/fused", block.t0, encode_block_f32(block), sequence=block.seq)
