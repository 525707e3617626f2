"""Whether one screen's good sensors are within their declared sensitivity tolerance, block by block.

The fit allows for ``[sensors] sensitivity_tolerance`` by leaning on what such errors cannot fake
(chiefly the corners' Z readings); that is right only while the sensors are within it. A Z axis flipped
on a corner, which the sensor check does not name, a sensor turned on its mounting, or sensitivities
well beyond the tolerance make the good sensors miss one rigid motion by far more than the tolerance
allows (:func:`~monitor.dsp.fusion_error.misfit`, χ² per sample: about its degrees of freedom 3N − 6
within it, at most 9N without noise; on four corner sensors 3 to 9 within ±0.3 % told 0.003, 8 to 29 at
±0.6 %, 77 to 304 at ±2 % and 107 to 710 with a Z axis flipped on a corner, five seeds of
``monitor simulate``, by hand). The check takes the median over the blocks of the last ``span_s`` (a
knock spoils a block or two) and is ``within`` once a span is seen and that median is at most the
:func:`limit`, until it is above twice the limit; it starts out of it, again whenever the good set
changes (:meth:`ToleranceCheck.regard`). Out of it, the fit is the plain one, as with the setting 0.

>>> c, good = ToleranceCheck(span_s=1.0), ("a", "b", "c", "d")   # four sensors: 6 dof, limit 36
>>> [c.update(t / 10 - 0.1, t / 10, 6.0, good) for t in range(1, 12)].index(True) + 1   # 0.1 s blocks: 0.8 s seen
8
>>> [c.update(t / 10 - 0.1, t / 10, 50.0, good) for t in range(12, 24)][-1], c.median   # 36 < 50 <= 72: stands
(True, 50.0)
>>> [c.update(t / 10 - 0.1, t / 10, 200.0, good) for t in range(24, 36)][-1], c.median   # a flipped Z: out
(False, 200.0)
>>> [c.update(t / 10 - 0.1, t / 10, 50.0, good) for t in range(36, 48)][-1]   # out, 50 does not bring it back
False
>>> c.regard(("a", "b", "c")), c.median != c.median   # a new good set: out, until a span is seen
(False, True)
>>> c.update(10.0, 13.0, 3.0, ("a", "b", "c"))   # one block of 3 s is a span
True
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

__all__ = ["ToleranceCheck", "limit"]

SEEN = 0.75  # of span_s: the blocks' cover that counts as a span seen


def limit(sensors: int) -> float:
    """The median χ² per sample at or below which ``sensors`` good ones are within their tolerance: six
    times the degrees of freedom, 6 (3N − 6), and at least the most errors within it make without noise, 9N
    (three sensors: 27 where 6 × 3 is 18). Above twice it they are out of it; between, the state stands."""
    return max(6.0 * (3 * sensors - 6), 9.0 * sensors)


@dataclass
class ToleranceCheck:
    """One screen's state (learned) over ``span_s`` (s of sample time) of blocks."""

    span_s: float
    within: bool = False
    median: float = math.nan  # of the last span's χ² per sample (nan: no span seen since the last change)
    good: tuple[str, ...] = ()  # the good sensors it speaks of, sorted
    _recent: deque[tuple[float, float, float]] = field(default_factory=deque)  # (block's t0, end, χ² per sample)

    def regard(self, good: tuple[str, ...]) -> bool:
        """The good set is now ``good`` (sorted): a change starts the check afresh; returns :attr:`within`."""
        if good != self.good:
            self.reset()
            self.good = good
        return self.within

    def update(self, t0: float, t_end: float, chi2: float, good: tuple[str, ...]) -> bool:
        """The block from ``t0`` to ``t_end`` (UNIX s) of the good sensors ``good`` (sorted) missed one rigid
        motion by ``chi2``; returns :attr:`within`."""
        self.regard(good)
        self._recent.append((t0, t_end, chi2))
        while t_end - self._recent[0][1] >= self.span_s:  # ended a span ago or more (never the newest)
            self._recent.popleft()
        if t_end - self._recent[0][0] < SEEN * self.span_s:
            return self.within
        values = sorted(v for _, _, v in self._recent)
        self.median, lim = values[len(values) // 2], limit(len(good))
        self.within = self.median <= lim or (self.within and self.median <= 2 * lim)
        return self.within

    def describe(self) -> str:
        """The state in words, for the screen's status."""
        if self.median != self.median:
            return "not judged yet: the fit is the plain one"
        words = "within it: the fit allows for it" if self.within else "out of it: the fit is the plain one"
        return f"{words} (misfit χ² {self.median:.1f} per sample on {3 * len(self.good) - 6} degrees of freedom)"

    def reset(self) -> None:
        """A restart: out of it until a span of blocks is seen again."""
        self.within, self.median = False, math.nan
        self._recent.clear()
