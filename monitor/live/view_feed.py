"""The views of a ``run --workers N`` daemon: fed over Zenoh in the command's own (router) process.

The workers analyse; the views (the dashboard, Foxglove, OPC UA: each a
:class:`~monitor.live.sinks.Sink`) live in the process that routes for them, and hear the fleet as
any Zenoh client does: the sensors' CentroidBlocks on ``<prefix>/*/centroid`` and the workers'
features and alerts on ``<prefix>/*/features``, ``<prefix>/*/alerts`` (``_monitor`` included). An
accelerometer screen's fusion is its worker's alone: its features and alerts reach the views, its
signals do not. The Zenoh callbacks only queue (bounded: beyond ``max_queue`` a sample is dropped
and counted in :attr:`ViewFeed.dropped`); one thread decodes and calls the sinks, so a slow view
holds back no worker.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
from collections.abc import Sequence

import zenoh

from ..io.codec import encoding_of, parse
from ..records import Alert, CentroidBlock, Features, Output
from .sinks import Sink, call_sinks

__all__ = ["ViewFeed"]

log = logging.getLogger("monitor.views")
LEAVES = ("centroid", "features", "alerts")


class ViewFeed:
    """Subscribes on ``session`` and hands ``sinks`` what the fleet publishes under ``prefix``."""

    def __init__(self, session: zenoh.Session, prefix: str, sinks: Sequence[Sink], max_queue: int = 20000):
        self.sinks = list(sinks)
        self.dropped = self.refused = self.sink_errors = 0
        self._queue: queue.Queue[tuple[str, bytes, str] | None] = queue.Queue(max_queue)
        self._thread = threading.Thread(target=self._run, name="monitor-views", daemon=True)
        self._thread.start()
        self._subs = [session.declare_subscriber(f"{prefix}/*/{leaf}", self._on_sample) for leaf in LEAVES]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            self._queue.put_nowait((str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding)))
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            try:
                self._hand(*item)
            except Exception as exc:  # noqa: BLE001 - a bad message costs itself, never the views
                self.refused += 1
                if self.refused % 100 == 1:
                    log.warning("views: %s refused (%s; logged every 100th)", item[0][:80], exc)

    def _hand(self, k: str, payload: bytes, encoding: str) -> None:
        leaf = k.rsplit("/", 1)[-1]
        if leaf == "centroid":
            block = parse(leaf, payload, encoding_of(encoding))
            if isinstance(block, CentroidBlock):
                self.sink_errors += call_sinks(self.sinks, "on_block", k, block, payload, failed=self.sink_errors)
            return
        d = json.loads(payload)
        out: list[Output] = [Features.from_dict(d) if leaf == "features" else Alert.from_dict(d)]
        self.sink_errors += call_sinks(self.sinks, "on_outputs", out, failed=self.sink_errors)

    def close(self) -> None:
        """Stop listening, hand over what is queued, close the views."""
        for sub in self._subs:
            sub.undeclare()
        self._queue.put(None)
        self._thread.join(timeout=5.0)
        call_sinks(self.sinks, "close")
