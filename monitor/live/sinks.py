"""What else hears the daemon: every analysed block and every output, for a view of the fleet.

A :class:`Sink` (a dashboard, a Foxglove server, an OPC UA server) is called on
the daemon's worker thread, after the outputs are published and recorded. It
must return at once (hand the data to a thread or event loop of its own), and
whatever it raises is counted (``Counters.sink_errors``), never passed on:
a view cannot stop the analysis. Replay calls the same two methods
(:func:`monitor.io.replay.replay`'s ``on_block`` and ``on_outputs``).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, Protocol

from ..records import CentroidBlock, Output

__all__ = ["Sink", "call_sinks"]

log = logging.getLogger("monitor.daemon")


class Sink(Protocol):
    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        """One block the pipeline accepted (``topic``: its key; ``payload``: the bytes it came as)."""

    def on_outputs(self, outputs: Sequence[Output]) -> None:
        """Features and alerts, in the order the pipeline produced them."""

    def close(self) -> None:
        """The daemon stops: release ports and threads."""

    def wants_every_block(self, screen_id: str) -> bool:
        """Whether the view shows ``screen_id``'s signals right now (a page or client has it open). The
        daemon and replay hand over every block anyway; the views of ``run --workers``, which hear the
        fleet over Zenoh, get each other screen's blocks at most once a second (:mod:`.view_feed`)."""


def call_sinks(sinks: Sequence[Sink], method: str, *args: Any, failed: int = 0) -> int:
    """``method(*args)`` on every sink; returns how many raised (logged every 100th, ``failed`` so far)."""
    errors = 0
    for sink in sinks:
        try:
            getattr(sink, method)(*args)
        except Exception:  # noqa: BLE001 - a view must not stop the analysis
            errors += 1
            if (failed + errors) % 100 == 1:
                log.exception("sink %s failed (logged every 100th)", type(sink).__name__)
    return errors
