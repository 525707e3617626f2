"""The daemon's ingest helpers: one payload into the pipeline, oversized payloads, the alert budget.

:func:`ingest` checks the key (refusing the monitor's own id, ``_monitor``),
refuses a payload too large to decode (the Zenoh callback queues an
:class:`Oversized` marker instead of its bytes), refuses
blocks too far ahead of this machine's clock, and reports the blocks refused as
out of order (they count toward a resync, so the daemon records them for
replay). :class:`AlertBudget` keeps alert chatter off the network and the log:
at most ``per_minute`` raises per screen and kind, a clear only for a raise
that went out; a slot idle for a minute is dropped.

>>> from monitor.records import Alert
>>> b = AlertBudget(1)
>>> up = Alert("s1", 1.0, "sensor_stale", "warning", True, None, None, None, "")
>>> down = Alert("s1", 2.0, "sensor_stale", "warning", False, None, None, None, "")
>>> [b.allow(up), b.allow(down), b.allow(up), b.allow(down)], b.suppressed
([True, True, False, False], 2)
"""

from __future__ import annotations

import logging
import queue
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import zenoh

from ..errors import ConfigError
from ..io.contract import MAX_PAYLOAD_BYTES, screen_of_key
from ..io.codec import LEAVES, encoding_of
from ..io.feed import analysed, feed
from ..pipeline.core import Pipeline
from ..records import Alert, Block, CentroidBlock, Output
from .supervise import MONITOR_ID

__all__ = ["ingest", "Ingested", "Oversized", "AlertBudget", "ByteQueue", "payload_of", "item_of", "check_limits"]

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


def ingest(pipeline: Pipeline, prefix: str, k: str, payload: bytes, max_ahead_s: float,
           encoding: str = "json") -> Ingested:
    """One payload from key ``k`` in ``encoding`` (:func:`~monitor.io.codec.encoding_of` the sample's)
    through the pipeline (the caller holds its lock); never raises."""
    leaf = k.rsplit("/", 1)[-1]
    got = Ingested(screen_of_key(prefix, k, leaf) if leaf in LEAVES else None, leaf)
    sid = got.screen_id
    if sid is None:
        pipeline.reject("bad_key", f"key {k[:80]!r} is not {prefix}/<id>/centroid or {prefix}/<id>/accel")
        return got
    if sid == MONITOR_ID:  # a sensor's blocks would mix with the monitor's own alerts there
        pipeline.reject("bad_screen_id", f"{MONITOR_ID} is the monitor's own id, never a screen's")
        return Ingested(None, leaf)
    if isinstance(payload, Oversized):
        pipeline.reject("too_large", f"{payload!r}, never decoded", sid)
        return got

    def on_reject(reason: str, block: Block | None) -> None:
        if reason == "out_of_order":
            got.behind = block

    try:
        got.block, got.outputs = feed(pipeline, payload, sid, time.time() + max_ahead_s, on_reject, leaf, encoding)
        got.analysed = None if got.block is None else analysed(pipeline, got.block)
    except Exception:  # noqa: BLE001 - a bug must not take the daemon down
        pipeline.reject("internal_error", "pipeline failed on this block", sid)
        log.exception("pipeline failed on a block of %s", sid)
    return got


class AlertBudget:
    """Per screen and alert slot (the kind; a sensor fault's also its sensor): at most ``per_minute`` raises
    go out; a clear goes out when its raise did."""

    def __init__(self, per_minute: int, clock: Callable[[], float] = time.monotonic):
        self.per_minute = per_minute
        self.suppressed = 0
        self._sent: dict[tuple[str, str], deque[float]] = {}
        self._active: set[tuple[str, str]] = set()  # raised and published, not yet cleared
        self._clock = clock
        self._swept = clock()

    def allow(self, alert: Alert) -> bool:
        k, now = (alert.screen_id, alert.slot), self._clock()
        if now - self._swept >= 60.0:
            self._sweep(now)
        if not alert.active:
            ok = k in self._active
            self._active.discard(k)
        else:
            sent = self._sent.setdefault(k, deque())
            while sent and now - sent[0] >= 60.0:
                sent.popleft()
            ok = len(sent) < self.per_minute
            if ok:
                sent.append(now)
                self._active.add(k)
        self.suppressed += not ok
        return ok

    def _sweep(self, now: float) -> None:
        """Drop the slots with no raise in the last minute and none standing (sensors renamed long ago)."""
        self._swept = now
        idle = [k for k, sent in self._sent.items() if k not in self._active and (not sent or now - sent[-1] >= 60.0)]
        for k in idle:
            del self._sent[k]

    def forget(self, screen_id: str) -> None:
        """An evicted screen: its budget goes with it."""
        for k in [k for k in self._sent if k[0] == screen_id]:
            del self._sent[k]
            self._active.discard(k)


def payload_of(sample: zenoh.Sample) -> bytes:
    """The sample's bytes, or an :class:`Oversized` marker when it is too large to decode."""
    size = len(sample.payload)
    return Oversized(size) if size > MAX_PAYLOAD_BYTES else sample.payload.to_bytes()


def item_of(sample: zenoh.Sample, k: str) -> Item:
    """What the subscriber callback queues of ``sample`` on key ``k``: (key, payload, arrival, the block
    encoding its Zenoh encoding names)."""
    return k, payload_of(sample), time.monotonic(), encoding_of(str(sample.encoding))


Item = tuple[str, bytes, float, str]  # key, payload, arrival (monotonic s), block encoding (json, protobuf)


class ByteQueue(queue.Queue[Item]):
    """A queue of (key, payload, arrival, encoding) bounded in items and in payload bytes (``queue.Full`` beyond);
    one key holds at most a quarter of either, so a flood on one key leaves room for the others."""

    def __init__(self, maxsize: int, max_bytes: float):
        super().__init__(maxsize)
        self.max_bytes, self.bytes = max_bytes, 0
        self._per_key: dict[str, list[int]] = {}  # key: [items, bytes] queued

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
