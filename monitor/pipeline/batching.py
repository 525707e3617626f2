"""Per-screen runs of blocks for :meth:`Pipeline.update_many <monitor.pipeline.core.Pipeline.update_many>`.

Recordings (and a fleet's stream) interleave screens block by block. A
:class:`Batcher` keeps a short pending list per screen and hands every screen's
list to the pipeline at once when one holds ``size`` blocks (their hops are then
fitted together: :func:`~monitor.pipeline.judging.judge_hops`), or one screen's
when :meth:`Batcher.flush` is called for it (a refused payload of that screen;
end of a file, end of the run: all).
Screens are independent, so every screen's outputs, alerts and refusals are the
same, in the same order, as one block at a time; only the order across screens
differs, and each result comes back with the caller's tag (e.g. the message's
index) to put it back in order.

A screen's first block, an AccelBlock (its fusion is read right after it) and,
with ``size`` 1, every block are processed at once, after that screen's pending
ones: screens start in order of first sight, as block by block.

>>> import numpy as np
>>> from monitor.pipeline.core import Pipeline
>>> from monitor.records import CentroidBlock
>>> b = Batcher(Pipeline(), size=3)
>>> blk = lambda sid, k: CentroidBlock(sid, k, 1765000000.0 + 0.1 * k, 1000.0, np.zeros((6, 100)))
>>> [len(b.add(blk(sid, k), (sid, k))) for k in range(4) for sid in "xy"]   # first sight; x has 3: all go
[1, 1, 0, 0, 0, 0, 5, 0]
>>> b.add(blk("x", 2), "again"), [(tag, getattr(r, "reason", "analysed")) for tag, r in b.flush()]
([], [(('y', 3), 'analysed'), ('again', 'out_of_order')])
"""

from __future__ import annotations

from typing import Generic, TypeVar

from ..errors import InvalidBlock
from ..records import AccelBlock, Block, Output
from .core import Pipeline

__all__ = ["Batcher", "Result", "BATCH_BLOCKS"]

BATCH_BLOCKS = 50  # blocks of one screen analysed together by default (5 s of 100-sample blocks at 1 kHz)
T = TypeVar("T")
Result = list[Output] | InvalidBlock  # a block's outputs, or why it was refused (the caller counts it)


class Batcher(Generic[T]):
    """Pending blocks per screen, handed to ``pipeline`` in runs of up to ``size`` (1: one at a time)."""

    def __init__(self, pipeline: Pipeline, size: int = BATCH_BLOCKS):
        if size < 1:
            raise ValueError(f"a batch holds at least one block, not {size}")
        self.pipeline, self.size = pipeline, size
        self._pending: dict[str, list[tuple[T, Block]]] = {}

    def add(self, block: Block, tag: T) -> list[tuple[T, Result]]:
        """Queue ``block``; returns the blocks processed now (tag, result), in their order."""
        sid = block.screen_id
        pending = self._pending.setdefault(sid, [])
        pending.append((tag, block))
        if isinstance(block, AccelBlock) or sid not in self.pipeline:
            return self.flush(sid)
        if len(pending) >= self.size:
            return self.flush()  # every screen's: their hops are fitted together
        return []

    def flush(self, screen_id: str | None = None) -> list[tuple[T, Result]]:
        """Process one screen's pending blocks (None: every screen's, in one call); returns (tag, result) of each."""
        ids = list(self._pending) if screen_id is None else [screen_id]
        items = [item for sid in ids for item in self._pending.pop(sid, [])]
        return list(zip([tag for tag, _ in items], self.pipeline.update_many([b for _, b in items]))) if items else []
