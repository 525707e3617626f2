"""Alert chatter kept off the network and the log: at most ``per_minute`` raises per screen and
alert slot, a clear only for a raise that went out; a slot idle for a minute is dropped.

>>> from monitor.records import Alert
>>> b = AlertBudget(1)
>>> up = Alert("s1", 1.0, "sensor_stale", "warning", True, None, None, None, "")
>>> down = Alert("s1", 2.0, "sensor_stale", "warning", False, None, None, None, "")
>>> [b.allow(up), b.allow(down), b.allow(up), b.allow(down)], b.suppressed
([True, True, False, False], 2)
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

from ..records import Alert

__all__ = ["AlertBudget"]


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
