"""Reading MCAP recordings in one sequential pass, including files cut short.

A recording whose writer was killed has no footer and may end inside a chunk.
:class:`RecordingReader` yields every message of every complete chunk, then
stops and says what it could not use (``lost_bytes``, and :meth:`loss`: the
time after which data is missing, which is true also when the lost data was never
written); it never raises for a truncated file, nor for one whose chunk is corrupt (it stops there, a chunk's
CRC checked: a flipped bit can decompress to other numbers that are still valid blocks). A file that is not MCAP raises
:class:`RecordingError` at once.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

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

    @property
    def lost_bytes(self) -> int:
        return 0 if self.complete else max(self.file_size - self.bytes_used, 0)

    def loss(self) -> str:
        """What a file cut short lost, in words ("" when complete)."""
        if self.complete:
            return ""
        after = "its start" if self.last_time_ns is None else time.strftime(
            "%Y-%m-%dT%H:%M:%S", time.gmtime(self.last_time_ns // 10**9)) + f".{self.last_time_ns % 10**9 // 10**8}Z"
        tail = f"; {self.lost_bytes} bytes at its end are an unfinished chunk" if self.lost_bytes else ""
        return f"the data after {after} could not be read (never written, or not finished){tail}"

    def __iter__(self) -> Iterator[RecordedMessage]:
        channels: dict[int, tuple[str, int, str]] = {}  # id: (topic, schema id, message encoding)
        schemas: dict[int, str] = {}
        with open(self.path, "rb") as f:
            records = StreamReader(f, validate_crcs=True, record_size_limit=1 << 30).records  # a chunk whose CRC
            # fails ends the reading there (a flipped bit decompresses to other numbers, still valid blocks)
            try:
                for rec in records:
                    if isinstance(rec, Message):
                        topic, sid, encoding = channels.get(rec.channel_id, ("", 0, ""))
                        self.last_time_ns = max(rec.log_time, self.last_time_ns or 0)
                        yield RecordedMessage(topic, schemas.get(sid, ""), rec.log_time, rec.data, encoding)
                    elif isinstance(rec, Channel):
                        channels[rec.id] = (rec.topic, rec.schema_id, rec.message_encoding)
                    elif isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Metadata):
                        self.metadata.append((rec.name, dict(rec.metadata)))
                    self.bytes_used = f.tell()
                self.complete = True
                self.bytes_used = self.file_size
            except InvalidMagic as exc:
                if self.bytes_used == 0:
                    raise RecordingError(f"{self.path} is not an MCAP file") from exc
                self.error = f"bad trailing data: {exc}"
            except (EndOfFile, McapError, struct.error, ValueError, EOFError, zstandard.ZstdError) as exc:
                if self.bytes_used == 0 and self.file_size < 8:
                    raise RecordingError(f"{self.path} is not an MCAP file") from exc
                self.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
