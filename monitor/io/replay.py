"""Offline replay: MCAP recordings through the daemon's own pipeline, as fast as the CPU allows.

Any recording works whose channels end in ``/centroid`` and carry CentroidBlocks
(JSON, or protobuf on a channel of message encoding ``protobuf``), or end in ``/accel`` and
carry AccelBlocks (JSON), whoever wrote it; an
AccelBlock goes through the same fusion and sensor check as in the daemon, and
``on_block`` sees its fusion (a daemon's ``/fused`` channel is never read back). Several files are one stream, in the order given
(rotated files of a daemon). The screen id comes from the topic
(``…/<id>/centroid``) and must match the payload's. Blocks the daemon rejected
were never recorded, except those refused as out of order (on ``…/<id>/rejected``:
they count toward a resync, so they are fed here in their place and refused
again), and blocks rejected here change nothing, so replaying a
daemon's recording reproduces its features and alerts. A daemon that recorded some screens' raw
blocks only around their alerts (``monitor run --record-raw``) says so in each file's ``raw_policy``
metadata record (``FileReport.raw_policy``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InvalidBlock, RecordingError
from ..pipeline.batching import BATCH_BLOCKS, Batcher, Result
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..pipeline.stage import BaselineStore
from ..pipeline.snapshot import ScreenSnapshot
from ..records import Alert, Block, CentroidBlock, Features, Output
from .codec import block_encoding, parse
from .feed import analysed, check_block
from .raw_policy import POLICY_METADATA
from .reader import RecordingReader

__all__ = ["replay", "replay_share", "collect", "ReplayResult", "FileReport", "BLOCK_SCHEMAS", "Progress",
           "carries_blocks"]

BLOCK_SCHEMAS = {  # the channels replay reads, by topic leaf, and the schemas they may carry
    "centroid": {"", "vibscreen.CentroidBlock"}, "rejected": {"", "vibscreen.CentroidBlock"},
    "accel": {"", "vibscreen.AccelBlock"}, "rejected_accel": {"", "vibscreen.AccelBlock"},
}
OPEN_LEAVES = {"centroid", "accel"}  # a sensor's own channels: JSON under any schema name (another writer's)


def carries_blocks(leaf: str, schema: str, message_encoding: str) -> bool:
    """Whether replay reads a channel of topic leaf ``leaf``: its schema one of ``BLOCK_SCHEMAS``', or any
    for JSON on a sensor's own leaf (the payloads are checked as every block is).

    >>> carries_blocks("centroid", "CentroidBlock", "json"), carries_blocks("centroid", "x.Other", "protobuf")
    (True, False)
    >>> carries_blocks("rejected", "x.Other", "json"), carries_blocks("features", "", "json")
    (False, False)
    """
    if schema in BLOCK_SCHEMAS.get(leaf, ()):
        return True
    return leaf in OPEN_LEAVES and message_encoding in ("json", "")  # not cbor, ros1, ...: not JSON


@dataclass
class FileReport:
    path: Path
    blocks: int = 0
    complete: bool = True
    lost_bytes: int = 0
    loss: str = ""  # what a file cut short lost, in words
    error: str | None = None
    unread: str = ""  # why the file was not read at all (not MCAP), e.g. "x.mcap is not an MCAP file"
    damaged: list[str] = field(default_factory=list)  # chunks skipped whole (bad CRC, not decompressing)
    damaged_bytes: int = 0
    unplaced: int = 0  # messages after a damaged chunk on channels that only it defined
    scenarios: list[dict[str, str]] = field(default_factory=list)  # ground-truth metadata records
    raw_policy: dict[str, str] = field(default_factory=dict)  # {"continuous", "ring_s"}; {}: every raw block


@dataclass
class ReplayResult:
    pipeline: Pipeline
    alerts: list[Alert] = field(default_factory=list)
    features: list[Features] = field(default_factory=list)
    files: list[FileReport] = field(default_factory=list)
    prefix: str = "screens"

    @property
    def screen_ids(self) -> list[str]:
        """The screens replayed, sorted."""
        return sorted(self.pipeline.screen_ids)

    def snapshot(self, screen_id: str) -> ScreenSnapshot:
        return self.pipeline.snapshot(screen_id)

    def summaries(self) -> list[dict[str, Any]]:
        return [self.pipeline.summary(sid) for sid in self.screen_ids]

    def warnings(self) -> list[str]:
        out = self.file_warnings()
        rej = self.pipeline.rejected
        if rej:
            out.append("rejected blocks: " + ", ".join(f"{k} {v}" for k, v in sorted(rej.items())))
        return out

    def file_warnings(self) -> list[str]:
        """What of the files could not be read: cut short, damaged chunks."""
        out = []
        for f in self.files:
            if f.unread:
                out.append(f"{f.unread}: skipped, the other recordings replayed")
            if not f.complete:
                out.append(f"{f.path} was cut short ({f.error}): replayed its {f.blocks} blocks up to the last "
                           f"complete chunk; {f.loss}")
            if f.damaged:
                unplaced = f"; {f.unplaced} later messages were on channels only they defined" if f.unplaced else ""
                out.append(f"{f.path}: {len(f.damaged)} damaged chunk(s) skipped, {f.damaged_bytes} bytes, their "
                           f"messages lost, the chunks after them replayed{unplaced}; first: {f.damaged[0]}")
        return out


OnBlock = Callable[[str, CentroidBlock, bytes], None]
OnOutputs = Callable[[list[Output]], None]
Progress = Callable[[int, int, str], None]  # (bytes read, bytes of all the files, the file's name)


def replay(paths: Sequence[str | Path], config: MonitorConfig | None = None, on_block: OnBlock | None = None,
           on_outputs: OnOutputs | None = None, progress: Progress | None = None,
           baselines: BaselineStore | None = None, batch: int = BATCH_BLOCKS, jobs: int = 1) -> ReplayResult:
    """Run recordings through a fresh pipeline; outputs are collected and passed to ``on_outputs``.

    ``on_block(topic, block, payload)`` sees every accepted block; ``progress(bytes read,
    bytes of all the files, file name)`` is called every 200 messages and at the end of each
    file; ``baselines``: commissioned screens' learned baselines (with ``baseline = "learn"``).
    ``batch``: up to this many blocks of a screen are analysed in one call
    (:class:`~monitor.pipeline.batching.Batcher`; 1: block by block, as the daemon does). The
    features, alerts and refusals are the same either way, and ``features``/``alerts`` come in
    the recording's order. ``on_block`` and ``on_outputs`` hear of each screen's blocks in order, each
    block's outputs right after it; across screens, a batch of one screen at a time. ``jobs`` > 1:
    the screens are shared out among that many processes (:mod:`.replay_jobs`; the same results),
    unless ``on_block`` or ``on_outputs`` must hear the replay (they run in this process). A file that is not
    MCAP is skipped (``FileReport.unread``); :class:`RecordingError` when none is.
    """
    if jobs > 1 and on_block is None and on_outputs is None:
        from .replay_jobs import replay_jobs

        result = replay_jobs(paths, config, progress, baselines, batch, jobs)
    else:
        result, done = replay_share(paths, config, on_block, on_outputs, progress, baselines, batch)
        result = collect(result, [done])
    if result.files and all(f.unread for f in result.files):  # not one of them is MCAP
        raise RecordingError(result.files[0].unread)
    return result


Done = list[tuple[int, list[Output]]]  # (message index in the whole replay, the outputs of its block)


def replay_share(paths: Sequence[str | Path], config: MonitorConfig | None, on_block: OnBlock | None,
                 on_outputs: OnOutputs | None, progress: Progress | None, baselines: BaselineStore | None,
                 batch: int, share: Callable[[str | None], bool] | None = None) -> tuple[ReplayResult, Done]:
    """:func:`replay` of the screens ``share(topic's screen id)`` accepts (None: all); its outputs not yet
    collected into the result, each with its message's index in the whole replay."""
    result = ReplayResult(Pipeline(config, baselines=baselines))
    run = _Run(result, Batcher(result.pipeline, batch), on_block, on_outputs, share)
    sizes = [Path(p).stat().st_size for p in paths] if progress is not None else [0] * len(paths)
    for i, path in enumerate(paths):
        shown = None if progress is None else _overall(progress, sum(sizes[:i]), sum(sizes), Path(path).name)
        result.files.append(_replay_file(run, Path(path), shown))
    return result, run.done


def collect(result: ReplayResult, done: Sequence[Done]) -> ReplayResult:
    """``result`` with the outputs of ``done`` (one list per share of the screens) in the recording's order."""
    for _, outputs in sorted((d for part in done for d in part), key=lambda d: d[0]):
        result.features += [o for o in outputs if isinstance(o, Features)]
        result.alerts += [o for o in outputs if not isinstance(o, Features)]
    return result


def _overall(progress: Progress, before: int, total: int, name: str) -> Callable[[int, int], None]:
    """A file's progress (bytes read, its size) as progress through all the files."""
    return lambda done, size: progress(before + min(done, size), max(total, before + size), name)


@dataclass
class _Message:
    order: int  # index in the whole replay
    topic: str
    payload: bytes
    key_screen: str | None
    block: Block


@dataclass
class _Run:
    """One replay's pending blocks and collected outputs (by message index)."""

    result: ReplayResult
    batcher: Batcher[_Message]
    on_block: OnBlock | None
    on_outputs: OnOutputs | None
    share: Callable[[str | None], bool] | None = None  # the screens this run analyses (None: all)
    file: FileReport = field(default_factory=lambda: FileReport(Path()))
    done: Done = field(default_factory=list)
    messages: int = 0

    def message(self, topic: str, payload: bytes, key_screen: str | None, leaf: str, encoding: str) -> None:
        """Parse and check one message's block and queue it (refused: counted, the screen's pending first)."""
        self.messages += 1
        try:
            block = parse(leaf, payload, encoding)
            check_block(block, key_screen)
        except InvalidBlock as exc:
            if key_screen is not None:
                self.take(self.batcher.flush(key_screen))
            self.result.pipeline.reject(exc.reason, str(exc), key_screen)
            return
        self.take(self.batcher.add(block, _Message(self.messages, topic, payload, key_screen, block)))

    def take(self, done: list[tuple[_Message, Result]]) -> None:
        """Count, show and keep what the pipeline made of processed blocks: per block, ``on_block``
        then ``on_outputs`` with its outputs, as block by block (a view may tie the two)."""
        for m, got in done:
            if isinstance(got, InvalidBlock):
                self.result.pipeline.reject(got.reason, str(got), m.key_screen)
                continue
            self.file.blocks += 1
            if self.on_block is not None:
                shown = analysed(self.result.pipeline, m.block)
                if shown is not None:
                    self.on_block(m.topic, shown, m.payload)
            self.done.append((m.order, got))
            if got and self.on_outputs is not None:
                self.on_outputs(got)


def _replay_file(run: _Run, path: Path, progress: Callable[[int, int], None] | None) -> FileReport:
    reader = RecordingReader(path)
    rep = run.file = FileReport(path)
    try:
        _read_file(run, reader, progress)
    except RecordingError as exc:  # not MCAP at all: this file is skipped, the others are replayed
        rep.unread = str(exc)
        return rep
    rep.complete, rep.lost_bytes, rep.error = reader.complete, reader.lost_bytes, reader.error
    rep.loss = reader.loss()
    rep.damaged, rep.damaged_bytes, rep.unplaced = reader.damaged, reader.damaged_bytes, reader.unplaced
    rep.scenarios = [values for name, values in reader.metadata if name == "scenario"]
    rep.raw_policy = next((values for name, values in reader.metadata if name == POLICY_METADATA), {})
    return rep


def _read_file(run: _Run, reader: RecordingReader, progress: Callable[[int, int], None] | None) -> None:
    for i, msg in enumerate(reader):
        parts = msg.topic.rsplit("/", 2)
        if not carries_blocks(parts[-1], msg.schema, msg.encoding):
            continue
        if len(parts) == 3:
            run.result.prefix = parts[0]
        sid = parts[-2] if len(parts) == 3 else None
        if run.share is not None and not run.share(sid):
            run.messages += 1  # another share's: its index stays the same in every share
            continue
        run.message(msg.topic, msg.data, sid, parts[-1], block_encoding(msg.encoding))
        if progress is not None and i % 200 == 0:
            progress(reader.bytes_used, reader.file_size)
    run.take(run.batcher.flush())  # the file's blocks are its own
    if progress is not None:
        progress(reader.file_size, reader.file_size)
