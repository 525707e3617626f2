"""The views of a ``run --workers N`` daemon: fed over Zenoh in the command's own (router) process.

The workers analyse; the views (the dashboard, Foxglove, OPC UA: each a
:class:`~monitor.live.sinks.Sink`) live in the process that routes for them, and hear the fleet as
any Zenoh client does: the sensors' CentroidBlocks on ``<prefix>/*/centroid`` and the workers'
features and alerts on ``<prefix>/*/features``, ``<prefix>/*/alerts`` (``_monitor`` included). An
accelerometer screen's fusion is its worker's alone: its features and alerts reach the views, its
signals do not. Decoding every block of a fleet would cost as much as a worker's intake, so a
screen's blocks are handed over in full only while a view shows its signals
(:meth:`~monitor.live.sinks.Sink.wants_every_block`: a screen page open, a Foxglove client
subscribed), and otherwise one block a second (its last data time, a sketch of its signals). The Zenoh
callbacks only queue (bounded as a daemon's intake is, :class:`~monitor.live.ingest.ByteQueue`:
beyond ``max_queue`` samples or ``max_bytes`` of payload, or a quarter of either on one key, a sample is
dropped and counted in :attr:`ViewFeed.dropped`; a payload over the contract's size is queued as a
marker and refused); one thread decodes and calls the sinks, so a slow view holds back no worker.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Sequence

import zenoh

from ..io.codec import parse
from ..io.feed import check_block
from ..records import Alert, CentroidBlock, Features, Output
from .ingest import ByteQueue, Item, Oversized, item_of
from .sinks import Sink, call_sinks

__all__ = ["ViewFeed"]

log = logging.getLogger("monitor.views")
LEAVES = ("centroid", "features", "alerts")
EVERY_S = 1.0  # a screen no view shows: one block per this long (arrival time)
SCREENS = 100_000  # screens whose last handed-over block is remembered
END: Item = ("", b"", 0.0, "")  # what close() queues last (a sample's key is never empty)


class ViewFeed:
    """Subscribes on ``session`` and hands ``sinks`` what the fleet publishes under ``prefix``."""

    def __init__(self, session: zenoh.Session, prefix: str, sinks: Sequence[Sink], max_queue: int = 20000,
                 max_bytes: float = 64 << 20):
        self.sinks = list(sinks)
        # asked per block: bound once (a view without the method gets every block)
        self._wants = [getattr(v, "wants_every_block", lambda _: True) for v in self.sinks]
        self.dropped = self.refused = self.sink_errors = 0
        self._queue = ByteQueue(max_queue, max_bytes)
        self._last: dict[str, float] = {}  # screen: arrival (monotonic s) of the last block handed over
        self._thread = threading.Thread(target=self._run, name="monitor-views", daemon=True)
        self._thread.start()
        self._subs = [session.declare_subscriber(f"{prefix}/*/{leaf}", self._on_sample) for leaf in LEAVES]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        k = str(sample.key_expr)
        if k.endswith("/centroid") and not self._due(k.rsplit("/", 2)[-2]):
            return
        try:
            self._queue.put_nowait(item_of(sample, k))
        except queue.Full:
            self.dropped += 1

    def _due(self, sid: str) -> bool:
        """Whether this block of ``sid`` goes to the views (see the module)."""
        now = time.monotonic()
        if now - self._last.get(sid, -EVERY_S) < EVERY_S and not any(wants(sid) for wants in self._wants):
            return False
        if len(self._last) >= SCREENS and sid not in self._last:
            self._last.clear()
        self._last[sid] = now
        return True

    def _run(self) -> None:
        while (item := self._queue.get()) is not END:
            try:
                self._hand(item)
            except Exception as exc:  # noqa: BLE001 - a bad message costs itself, never the views
                self.refused += 1
                if self.refused % 100 == 1:
                    log.warning("views: %s refused (%s; logged every 100th)", item[0][:80], exc)

    def _hand(self, item: Item) -> None:
        k, payload, _, encoding = item
        if isinstance(payload, Oversized):
            raise ValueError(f"{payload!r}, never decoded")
        sid, leaf = k.rsplit("/", 2)[-2:]
        if leaf == "centroid":
            block = parse(leaf, payload, encoding)
            check_block(block, sid)  # as a worker does: a block naming another screen is refused
            if isinstance(block, CentroidBlock):
                self.sink_errors += call_sinks(self.sinks, "on_block", k, block, payload, failed=self.sink_errors)
            return
        d = json.loads(payload)
        out: list[Output] = [Features.from_dict(d) if leaf == "features" else Alert.from_dict(d)]
        if out[0].screen_id != sid:
            raise ValueError(f"screen_id {out[0].screen_id!r} under another screen's key")
        self.sink_errors += call_sinks(self.sinks, "on_outputs", out, failed=self.sink_errors)

    def close(self) -> None:
        """Stop listening, hand over what is queued, close the views."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(END)  # no bytes and a key of its own: it waits for room for one item, never refused
        self._thread.join(timeout=5.0)
        call_sinks(self.sinks, "close")
