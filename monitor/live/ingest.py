"""The daemon's ingest helpers: payloads into the pipeline, oversized payloads, the bounded queue.

:func:`ingest` takes the payloads the worker found queued, in order. It checks
each key (refusing the monitor's own id, ``_monitor``), refuses a payload too
large to decode (the Zenoh callback queues an :class:`Oversized` marker instead
of its bytes) and blocks too far ahead of this machine's clock, and reports the
blocks refused as out of order (they count toward a resync, so the daemon
records them for replay). Each screen's consecutive CentroidBlocks are analysed
together (:meth:`Pipeline.update_many <monitor.pipeline.core.Pipeline.update_many>`):
the outputs are those of one payload at a time, and a backlog costs less per
block than a trickle.

>>> from monitor.io.codec import encode
>>> from monitor.physics.simulator import simulate
>>> from monitor.physics.scenario import Scenario
>>> p = Pipeline()
>>> blocks = list(simulate(p.model, Scenario(duration_s=14)))
>>> items = [("screens/s1/centroid", encode(b), "json") for b in blocks] + [("screens/x", b"{}", "json")]
>>> got = ingest(p, "screens", items, 10 ** 10)
>>> sum(g.block is not None for g in got), sum(len(g.outputs) for g in got), dict(p.rejected)
(140, 2, {'bad_key': 1})
>>> ingest(p, "screens", items[:1], 10 ** 10)[0].behind.seq, dict(p.rejected)   # seq 0 again: refused
(0, {'bad_key': 1, 'out_of_order': 1})
"""

from __future__ import annotations

import logging
import queue
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import zenoh

from ..constants import MONITOR_ID, OWN_ID_REFUSED
from ..errors import ConfigError, InvalidBlock
from ..io.contract import MAX_PAYLOAD_BYTES, screen_of_key
from ..io.codec import LEAVES, encoding_of, parse
from ..io.feed import analysed, check_block
from ..pipeline.core import Pipeline
from ..records import AccelBlock, Block, CentroidBlock, Output

__all__ = ["ingest", "Ingested", "Oversized", "ByteQueue", "Payload", "payload_of", "item_of", "check_limits"]

T = TypeVar("T")
LIMITS = {"max_queue_bytes": "--max-queue-mb", "max_ahead_s": "", "evict_after_s": "--evict-after",
          "alerts_per_minute": "", "queue_size": ""}  # daemon options that must be > 0

log = logging.getLogger("monitor.daemon")


def check_limits(opts: T) -> T:
    """The daemon's ingest limits are numbers > 0 (NaN is not); raises :class:`ConfigError` naming the option."""
    for name, flag in LIMITS.items():
        v = getattr(opts, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < float("inf"):
            shown = v / (1 << 20) if name == "max_queue_bytes" and isinstance(v, (int, float)) else v
            raise ConfigError(f"{flag or name} must be a number > 0, got {shown!r}")
    return opts


class Oversized(bytes):
    """Stands in the queue for a payload over ``MAX_PAYLOAD_BYTES`` (never copied, never decoded)."""

    def __new__(cls, size: int) -> "Oversized":
        obj = super().__new__(cls, b"")
        obj.size = size
        return obj

    size: int

    def __repr__(self) -> str:
        return f"a payload of {self.size} bytes (over {MAX_PAYLOAD_BYTES >> 20} MB)"


@dataclass
class Ingested:
    screen_id: str | None
    leaf: str = "centroid"  # the key's last segment: centroid or accel
    block: Block | None = None  # accepted
    analysed: CentroidBlock | None = None  # the centroid motion it was analysed as (an AccelBlock: fused)
    outputs: list[Output] = field(default_factory=list)
    behind: Block | None = None  # refused as out of order: counts toward a resync


Payload = tuple[str, bytes, str]  # key, payload, block encoding (json, protobuf)


def ingest(pipeline: Pipeline, prefix: str, payloads: Sequence[Payload], max_ahead_s: float,
           excused: Collection[int] = ()) -> list[Ingested]:
    """Each payload (key, bytes, :func:`~monitor.io.codec.encoding_of` the sample's) through the pipeline,
    in order (the caller holds its lock): what became of each; never raises. The gap before the payloads
    at ``excused`` indexes is the monitor's own loss (``Pipeline.excuse_gap``)."""
    not_after = time.time() + max_ahead_s
    gots: list[Ingested] = []
    run: list[tuple[Ingested, Block]] = []  # parsed CentroidBlocks, not yet analysed
    for i, (k, payload, encoding) in enumerate(payloads):
        got, block = _parsed(prefix, k, payload, encoding, not_after)
        gots.append(got)
        if i in excused and got.screen_id is not None and not isinstance(block, InvalidBlock):
            pipeline.excuse_gap(got.screen_id, block.t0)
        if isinstance(block, InvalidBlock):
            if got.screen_id not in pipeline and any(g.screen_id == got.screen_id for g, _ in run):
                _analyse(pipeline, run)  # its blocks before start the screen whose counts take this, as one by one
            pipeline.reject(block.reason, str(block), got.screen_id)
        elif isinstance(block, AccelBlock):  # its fusion is read right after it: on its own
            _analyse(pipeline, run)
            _analyse(pipeline, [(got, block)])
        else:
            run.append((got, block))
    _analyse(pipeline, run)
    return gots


def _parsed(prefix: str, k: str, payload: bytes, encoding: str, not_after: float) -> tuple[Ingested, Block | InvalidBlock]:
    """The key checked and the payload parsed and checked: the block, or why it is refused (for the caller to count)."""
    leaf = k.rsplit("/", 1)[-1]
    got = Ingested(screen_of_key(prefix, k, leaf) if leaf in LEAVES else None, leaf)
    if got.screen_id is None:
        return got, InvalidBlock("bad_key", f"key {k[:80]!r} is not {prefix}/<id>/centroid or {prefix}/<id>/accel")
    if got.screen_id == MONITOR_ID:  # a sensor's blocks would mix with the monitor's own alerts there
        return Ingested(None, leaf), InvalidBlock("bad_screen_id", OWN_ID_REFUSED)
    if isinstance(payload, Oversized):
        return got, InvalidBlock("too_large", f"{payload!r}, never decoded")
    try:
        block = parse(leaf, payload, encoding)
        check_block(block, got.screen_id, not_after)
        return got, block
    except InvalidBlock as exc:
        return got, exc


def _analyse(pipeline: Pipeline, run: list[tuple[Ingested, Block]]) -> None:
    """The parsed blocks through the pipeline, each screen's together; each result goes to its Ingested."""
    if not run:
        return
    try:
        results = pipeline.update_many([b for _, b in run], isolate=True)  # one screen's bug: its blocks
    except Exception:  # noqa: BLE001 - a bug must not take the daemon down
        for got, _ in run:
            pipeline.reject("internal_error", "pipeline failed on this block", got.screen_id)
        log.exception("pipeline failed on %d blocks of %s", len(run), sorted({str(g.screen_id) for g, _ in run}))
        results = []
    for (got, block), res in zip(run, results):
        if isinstance(res, InvalidBlock):
            pipeline.reject(res.reason, str(res), got.screen_id)
            got.behind = block if res.reason == "out_of_order" else None
        else:
            got.block, got.outputs, got.analysed = block, res, analysed(pipeline, block)
    run.clear()


def payload_of(sample: zenoh.Sample) -> bytes:
    """The sample's bytes, or an :class:`Oversized` marker when it is too large to decode."""
    size = len(sample.payload)
    return Oversized(size) if size > MAX_PAYLOAD_BYTES else sample.payload.to_bytes()


def item_of(sample: zenoh.Sample, k: str) -> Item:
    """What the subscriber callback queues of ``sample`` on key ``k``: (key, payload, arrival, the block
    encoding its Zenoh encoding names)."""
    return k, payload_of(sample), time.monotonic(), encoding_of(str(sample.encoding))


Item = tuple[str, bytes, float, str]  # key, payload, arrival (monotonic s), block encoding (json, protobuf)
EARLY_FILL = 0.5  # a queue fuller than this (of either bound) refuses blocks by their screen's shedding rank
# (half: the worker's lot in hand, up to 1,000 payloads, counts against the bytes, so a narrower band swung
# with each lot between refusing nothing and refusing every screen)


class ByteQueue(queue.Queue[Item]):
    """A queue of (key, payload, arrival, encoding) bounded in items and in payload bytes (``queue.Full`` beyond);
    one key holds at most a quarter of either, so a flood on one key leaves room for the others."""

    def __init__(self, maxsize: int, max_bytes: float):
        super().__init__(maxsize)
        self.max_bytes, self.bytes = max_bytes, 0
        self._per_key: dict[str, list[int]] = {}  # key: [items, bytes] queued

    def take(self, limit: int, timeout: float) -> list[Item]:
        """The next item (waiting at most ``timeout`` s; none: ``[]``) and what else is queued, up to ``limit``;
        their bytes count against ``max_bytes`` until :meth:`done` (the lot is still in memory)."""
        try:
            items = [self.get(timeout=timeout)]
        except queue.Empty:
            return []
        with self.mutex:
            while self.queue and len(items) < limit:
                items.append(self._get())
            self.bytes += sum(len(item[1]) for item in items)
        return items

    def done(self, items: Sequence[Item]) -> None:
        """The lot from :meth:`take` processed: its bytes freed, each item's task done."""
        with self.mutex:
            self.bytes -= sum(len(item[1]) for item in items)
            self.not_full.notify(len(items))
        for _ in items:
            self.task_done()

    def wait_done(self, timeout: float) -> bool:
        """Block until every item put was taken and marked done (False: not within ``timeout`` s)."""
        end = time.monotonic() + timeout
        while self.unfinished_tasks:
            if time.monotonic() > end:
                return False
            time.sleep(0.02)
        return True

    def put_ranked(self, item: Item, rank: Callable[[], float]) -> None:
        """:meth:`put_nowait`, but beyond ``EARLY_FILL`` of either bound a block whose screen's ``rank()`` (its
        place in the shedding order, :meth:`~monitor.live.shedding.Shedder.priority`; asked only then) is at
        or above (1 - fill) / (1 - EARLY_FILL) is refused too (``queue.Full``): a nearly full queue drops the
        blocks of the screens shedding would turn away first, so the others stay whole before the first cut."""
        with self.mutex:
            fill = max(self.bytes / self.max_bytes, self._qsize() / self.maxsize if self.maxsize > 0 else 0.0)
        if fill > EARLY_FILL and rank() >= (1.0 - fill) / (1.0 - EARLY_FILL):
            raise queue.Full
        self.put_nowait(item)

    def backlog_s(self) -> float:
        """How long the oldest item has waited (0 when empty), s."""
        with self.mutex:
            return time.monotonic() - self.queue[0][2] if self.queue else 0.0

    def _put(self, item: Item) -> None:  # under the queue's mutex: bounds checked and item counted at once
        n, size = self._per_key.get(item[0], (0, 0))
        if self.bytes + len(item[1]) > self.max_bytes or 4 * (size + len(item[1])) > self.max_bytes or (
                self.maxsize > 0 and 4 * n >= self.maxsize):
            raise queue.Full  # out of put(), which then counts no task
        self.bytes += len(item[1])
        held = self._per_key.setdefault(item[0], [0, 0])
        held[0] += 1
        held[1] += len(item[1])
        super()._put(item)

    def _get(self) -> Item:
        item = super()._get()
        self.bytes -= len(item[1])
        held = self._per_key[item[0]]
        held[0] -= 1
        held[1] -= len(item[1])
        if not held[0]:
            del self._per_key[item[0]]
        return item
