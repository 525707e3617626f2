"""Reading MCAP recordings in one sequential pass, including files cut short.

A recording whose writer was killed has no footer and may end inside a chunk.
:class:`RecordingReader` yields every message of every complete chunk, then
stops and says what it could not use (``lost_bytes``, and :meth:`loss`: the
time after which data is missing, which is true also when the lost data was never
written); it never raises for a truncated file. A chunk that is damaged (its CRC fails, or it does not
decompress: a flipped bit can decompress to other numbers that are still valid blocks) is skipped
whole and said in ``damaged``; the chunks after it are read on, their channels taken from the file's
summary where the damaged chunk held their definitions. A file that is not MCAP raises
:class:`RecordingError` at once.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from typing import Any
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ..errors import RecordingError
from ..user_files import check_regular_file

__all__ = ["RecordingReader", "RecordedMessage", "RecordingError"]


@dataclass
class RecordedMessage:
    topic: str
    schema: str  # schema name, "" when the channel has none
    log_time_ns: int
    data: bytes
    encoding: str = "json"  # the channel's message_encoding


class RecordingReader:
    """Iterate a recording's messages in file order; metadata is collected on the way."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.file_size = check_regular_file(self.path, str(self.path), RecordingError).stat().st_size
        self.metadata: list[tuple[str, dict[str, str]]] = []  # (name, values), in file order
        self.complete = False  # the footer was reached
        self.error: str | None = None
        self.bytes_used = 0  # end of the last record read whole
        self.last_time_ns: int | None = None  # latest log time of a message read
        self.damaged: list[str] = []  # one line per chunk skipped whole, e.g. "chunk at byte 1234 (...)"
        self.damaged_bytes = 0  # their size in the file
        self.unplaced = 0  # messages after a damaged chunk whose channel it alone defined (no summary)
        self._cut = True  # what ended an incomplete reading: the end of the file (else damage)

    @property
    def lost_bytes(self) -> int:
        return 0 if self.complete else max(self.file_size - self.bytes_used, 0)

    def loss(self) -> str:
        """What a file cut short lost, in words ("" when complete)."""
        if self.complete:
            return ""
        after = "its start" if self.last_time_ns is None else time.strftime(
            "%Y-%m-%dT%H:%M:%S", time.gmtime(self.last_time_ns // 10**9)) + f".{self.last_time_ns % 10**9 // 10**8}Z"
        why, rest = ("never written, or not finished", "are an unfinished chunk") if self._cut else ("damaged",
                                                                                                    "were not read")
        tail = f"; {self.lost_bytes} bytes at its end {rest}" if self.lost_bytes else ""
        return f"the data after {after} could not be read ({why}){tail}"

    def __iter__(self) -> Iterator[RecordedMessage]:
        channels: dict[int, tuple[str, int, str]] = {}  # id: (topic, schema id, message encoding)
        schemas: dict[int, str] = {}
        with open(self.path, "rb") as f:
            # chunks come whole and are opened here, their CRCs checked, so that a damaged one is skipped
            records = StreamReader(f, emit_chunks=True, record_size_limit=1 << 30).records
            try:
                for rec in records:
                    inner = self._opened(rec, f.tell() - self.bytes_used, channels, schemas) if isinstance(
                        rec, Chunk) else [rec]
                    for r in inner:
                        if isinstance(r, Message):
                            if r.channel_id not in channels and self.damaged:
                                self.unplaced += 1
                            topic, sid, encoding = channels.get(r.channel_id, ("", 0, ""))
                            self.last_time_ns = max(r.log_time, self.last_time_ns or 0)
                            yield RecordedMessage(topic, schemas.get(sid, ""), r.log_time, r.data, encoding)
                        elif isinstance(r, Channel):
                            channels[r.id] = (r.topic, r.schema_id, r.message_encoding)
                        elif isinstance(r, Schema):
                            schemas[r.id] = r.name
                        elif isinstance(r, Metadata):
                            self.metadata.append((r.name, dict(r.metadata)))
                    self.bytes_used = f.tell()
                self.complete = True
                self.bytes_used = self.file_size
            except InvalidMagic as exc:
                if self.bytes_used == 0:
                    raise RecordingError(f"{self.path} is not an MCAP file") from exc
                self.error, self._cut = f"bad trailing data: {exc}", False
            except (EndOfFile, McapError, struct.error, ValueError, EOFError, zstandard.ZstdError, OverflowError,
                    MemoryError) as exc:  # a damaged record length or header: the reading ends there
                if self.bytes_used == 0 and self.file_size < 8:
                    raise RecordingError(f"{self.path} is not an MCAP file") from exc
                self.error, self._cut = _described(exc), isinstance(exc, EndOfFile)

    def _opened(self, chunk: Chunk, size: int, channels: dict[int, tuple[str, int, str]],
                schemas: dict[int, str]) -> list[Any]:
        """The records of a chunk (of ``size`` bytes in the file), its CRC checked; none when it is damaged: it
        is noted, and the first time the file's summary is read, as it may have held the only definition of
        some channels."""
        try:
            return breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:  # noqa: BLE001 - any failure to open it is damage: ZstdError, CRCValidationError,
            why = _described(exc)  # lz4's RuntimeError, an OverflowError or MemoryError of a bad size
        start = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(chunk.message_start_time // 10**9))
        self.damaged.append(f"chunk at byte {self.bytes_used} ({size} bytes, messages from {start}): {why}")
        self.damaged_bytes += size
        if len(self.damaged) == 1:
            self._adopt_summary(channels, schemas)
        return []

    def _adopt_summary(self, channels: dict[int, tuple[str, int, str]], schemas: dict[int, str]) -> None:
        """Take the channels and schemas not yet known from the file's summary (none in a file cut short)."""
        try:
            with open(self.path, "rb") as f:
                summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - a file cut short has no summary; its later chunks may still define
            return
        if summary is not None:
            schemas.update({i: s.name for i, s in summary.schemas.items()})
            channels.update({i: (c.topic, c.schema_id, c.message_encoding) for i, c in summary.channels.items()
                             if i not in channels})


def _described(exc: BaseException) -> str:
    """``"ZstdError: ..."``, or the bare type name when the exception says nothing."""
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
