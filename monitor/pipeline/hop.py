"""The hop clock: the rolling window of segments, and a hop every ``hop_s`` once it is full.

Times are the samples' own (s since the screen's reference time), so a hop
falls at the same sample whether the blocks come live or from a recording.

>>> import numpy as np
>>> from monitor.dsp.demod import SegmentEnd
>>> from monitor.dsp.window import Segment
>>> clock = HopClock(window_s=1.0, hop_s=0.5)
>>> seg = lambda k: SegmentEnd(100 * k + 100, 0.1 * k + 0.1, Segment(0.1 * k + 0.05, 0.1, 100, np.ones(6, complex), np.zeros(6)))
>>> [k for k in range(20) if clock.update(seg(k))]
[9, 14, 19]
"""

from __future__ import annotations

from ..dsp.demod import SegmentEnd
from ..dsp.window import Rolling

__all__ = ["HopClock"]


class HopClock:
    """Keeps the last ``window_s`` seconds of segments; says when a hop is due."""

    def __init__(self, window_s: float, hop_s: float):
        self.window_s, self.hop_s = window_s, hop_s
        self.rolling = Rolling(window_s)
        self.next_hop: float | None = None  # s since the reference time

    def reset(self) -> None:
        self.rolling.clear()
        self.next_hop = None

    def get(self) -> Rolling:
        """The window."""
        return self.rolling

    def update(self, end: SegmentEnd) -> bool:
        """Add a finished segment; True when a hop is due now."""
        self.rolling.update(end.segment)
        t_end = end.t_end
        if self.rolling.span < self.window_s - 1e-6:
            return False
        if self.next_hop is None:
            self.next_hop = t_end
        if t_end < self.next_hop - 1e-6:
            return False
        while self.next_hop <= t_end + 1e-6:
            self.next_hop += self.hop_s
        return True
