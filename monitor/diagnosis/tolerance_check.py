"""Whether one screen's good sensors are within their declared sensitivity tolerance, block by block.

The fit allows for ``[sensors] sensitivity_tolerance`` by leaning on what such errors cannot fake
(chiefly the corners' Z readings); that is right only while the sensors are within it. A Z axis flipped
on a corner, which the sensor check does not name, a sensor turned on its mounting, or sensitivities
well beyond the tolerance make the good sensors miss one rigid motion by far more than the tolerance
allows (:func:`~monitor.dsp.fusion_error.misfit`, χ² per sample: about its degrees of freedom 3N − 6
within it; on four corner sensors 3 to 9 within ±0.3 % told 0.003, 8 to 29 at ±0.6 %, 77 to 304 at ±2 %
and 107 to 710 with a Z axis flipped on a corner, five seeds of ``monitor simulate``, by hand). The check
takes the median of the last ``span_s`` of blocks (a knock spoils a block or two) and is ``within`` once
that is at most ``OPEN`` times the degrees of freedom, until it is above ``CLOSE`` times them; it starts
out of it, again whenever the good set changes, and stays out while the good sensors leave no
redundancy. Out of it, the fit is the plain one, as with the setting off.

>>> c, good = ToleranceCheck(span_s=1.0), ("a", "b", "c", "d")   # blocks of 0.1 s, four sensors (6 dof)
>>> [c.update(t / 10, 6.0, 6, good) for t in range(1, 12)][-3:]   # a span seen, within: 6 <= 36
[False, True, True]
>>> [c.update(t / 10, 200.0, 6, good) for t in range(12, 19)][-3:], c.median   # a flipped Z from 1.2 s
([True, False, False], 200.0)
>>> c.update(1.8, 3.0, 3, ("a", "b", "c")), c.median != c.median   # a new good set: out, until a span is seen
(False, True)
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

__all__ = ["ToleranceCheck", "OPEN", "CLOSE"]

OPEN = 6.0  # × the degrees of freedom: the median χ² per sample at or below which the sensors are within
CLOSE = 12.0  # × the degrees of freedom: above it they are out of it (between the two the state stands)


@dataclass
class ToleranceCheck:
    """One screen's state (learned) over ``span_s`` (s of sample time) of blocks."""

    span_s: float
    within: bool = False
    median: float = math.nan  # of the last span's χ² per sample (nan: no span seen since the last change)
    good: tuple[str, ...] = ()  # the good sensors it speaks of, sorted
    _recent: deque[tuple[float, float]] = field(default_factory=deque)  # (block's end, χ² per sample)

    def update(self, t_end: float, chi2: float | None, dof: int, good: tuple[str, ...]) -> bool:
        """The block ending at ``t_end`` (UNIX s) of the good sensors ``good`` missed one rigid motion by
        ``chi2`` with ``dof`` degrees of freedom (None: no redundancy); returns :attr:`within`."""
        if good != self.good or chi2 is None:
            self.reset()
            self.good = good
            if chi2 is None:
                return False
        self._recent.append((t_end, chi2))
        while t_end - self._recent[0][0] > self.span_s:
            self._recent.popleft()
        if t_end - self._recent[0][0] < 0.9 * self.span_s:
            return self.within
        values = sorted(v for _, v in self._recent)
        self.median = values[len(values) // 2]
        self.within = self.median <= OPEN * dof or (self.within and self.median <= CLOSE * dof)
        return self.within

    def describe(self) -> str:
        """The state in words, for the screen's status."""
        dof = 3 * len(self.good) - 6
        if self.median != self.median:
            return "not judged yet: the fit is the plain one"
        words = "within it: the fit allows for it" if self.within else "out of it: the fit is the plain one"
        return f"{words} (misfit χ² {self.median:.1f} per sample on {dof} degrees of freedom)"

    def reset(self) -> None:
        """A restart: out of it until a span of blocks is seen again."""
        self.within, self.median = False, math.nan
        self._recent.clear()
