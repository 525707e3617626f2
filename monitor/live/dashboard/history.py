"""A screen's bounded trend for the dashboard: every hop of the last minutes, one point a bucket for hours.

A point is ``(time, health, health_sigma, health_paper, mass_factor)``. Points
younger than ``recent_s`` are all kept; older ones fold into buckets of
``bucket_s``, each keeping its worst point (the lowest health: what an operator
must not miss), for ``span_s``. So a screen's trend never holds more than
``recent_s / hop + span_s / bucket_s`` points, however long the daemon runs.

>>> t = Trend(recent_s=10, bucket_s=60, span_s=3600)
>>> for i in range(200):
...     t.add((i * 2.0, 1.0 - (i == 50) * 0.3, 0.01, 0.9, 1.0))
>>> pts = t.points()
>>> len(pts), pts[-1][0], min(p[1] for p in pts)
(13, 398.0, 0.7)
>>> [p[0] for p in t.points(since=392.0)]
[394.0, 396.0, 398.0]
"""

from __future__ import annotations

from collections import deque
from typing import TypeAlias

__all__ = ["Point", "Trend", "RECENT_S", "BUCKET_S", "SPAN_S"]

Point: TypeAlias = tuple[float, float | None, float | None, float | None, float | None]

RECENT_S = 900.0  # every hop of the last 15 min
BUCKET_S = 60.0  # then one point a minute
SPAN_S = 12 * 3600.0  # for 12 h
MAX_RECENT = 4000  # a hard bound on the recent tier whatever the hop


def _worse(a: Point, b: Point) -> Point:
    """The point with the lower health (a point with a health beats one without)."""
    if a[1] is None:
        return b
    if b[1] is None:
        return a
    return b if b[1] < a[1] else a


class Trend:
    """Health and material-load trend of one screen, bounded in points."""

    def __init__(self, recent_s: float = RECENT_S, bucket_s: float = BUCKET_S, span_s: float = SPAN_S):
        self.recent_s, self.bucket_s, self.span_s = recent_s, bucket_s, span_s
        self._recent: deque[Point] = deque(maxlen=MAX_RECENT)
        self._old: deque[Point] = deque(maxlen=int(span_s / bucket_s) + 2)
        self._bucket: int | None = None  # index of the last old bucket

    def add(self, point: Point) -> None:
        """Append one hop's point (times rising; an earlier one restarts the trend: a new timeline)."""
        if self._recent and point[0] < self._recent[-1][0]:
            self._recent.clear()
            self._old.clear()
            self._bucket = None
        self._recent.append(point)
        while self._recent and self._recent[0][0] < point[0] - self.recent_s:
            self._fold(self._recent.popleft())
        while self._old and self._old[0][0] < point[0] - self.span_s:
            self._old.popleft()

    def _fold(self, p: Point) -> None:
        index = int(p[0] // self.bucket_s)
        if self._old and index == self._bucket:
            self._old[-1] = _worse(self._old[-1], p)
        else:
            self._old.append(p)
            self._bucket = index

    def points(self, since: float | None = None) -> list[Point]:
        """The trend, oldest first; with ``since``, only points after that time."""
        pts = [*self._old, *self._recent]
        return pts if since is None else [p for p in pts if p[0] > since]
