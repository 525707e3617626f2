"""A sensor that clips: its readings pinned at the top or bottom of its range.

An accelerometer driven past its range (or a saturated input stage) reads its full-scale value for as
long as the motion is beyond it: flat tops, the same value sample after sample at the block's
extreme. It misses the rigid motion of the others by a few per cent only (its peaks are cut), which
on four coplanar sensors cannot be told from its neighbour's, so it is named by its flat tops:
:func:`pinned` counts, per sensor, the samples of its most pinned axis that equal that axis's
maximum or minimum in the block (three or more alike: a real signal's extreme is one sample, and noise
does not repeat it); :class:`ClipWatch` names a sensor pinned in more than ``share`` of the samples of
a verdict of ``judge_s``. A sensor that reads one value throughout (dead) is not pinned.

>>> x = np.sin(np.linspace(0.0, 20.0, 1000))
>>> data = np.stack([np.stack([x, x, x]), np.stack([x, np.clip(x, -2.0, 0.8), x])])
>>> pinned(data).tolist()
[0, 204]
>>> w = ClipWatch(judge_s=1.0, fs=1000.0)
>>> w.update(("a", "b"), data[..., :500]), w.update(("a", "b"), data[..., 500:])
([], [('b', 'clips: 20% of its samples pinned at the top or bottom of its range (over-range?)')])
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["pinned", "ClipWatch", "PIN_SHARE"]

PIN_SHARE = 0.05  # of a verdict's samples pinned at an extreme: clipping
_ALIKE = 3  # samples at one extreme before they count as pinned


def pinned(data: np.ndarray) -> np.ndarray:
    """(N,): per sensor of ``data`` (N, 3, n), the samples of its most pinned axis at that axis's max or min."""
    hi, lo = data.max(axis=2, keepdims=True), data.min(axis=2, keepdims=True)
    at_hi, at_lo = (data == hi).sum(axis=2), (data == lo).sum(axis=2)
    moving = hi[..., 0] > lo[..., 0]
    count = np.where(at_hi >= _ALIKE, at_hi, 0) + np.where(at_lo >= _ALIKE, at_lo, 0)
    return np.where(moving, count, 0).max(axis=1)


@dataclass
class ClipWatch:
    """Pinned samples of one screen's sensors, summed per verdict (learned state)."""

    judge_s: float
    fs: float
    share: float = PIN_SHARE
    _pinned: dict[str, int] = field(default_factory=dict)
    _n: int = 0

    def update(self, names: tuple[str, ...], data: np.ndarray) -> list[tuple[str, str]]:
        """One block (``data`` (N, 3, n) of sensors ``names``); at each verdict, (sensor, why) to leave out."""
        for name, k in zip(names, pinned(data).tolist()):
            self._pinned[name] = self._pinned.get(name, 0) + int(k)
        self._n += data.shape[2]
        if self._n < self.judge_s * self.fs:
            return []
        out = [(k, f"clips: {v / self._n:.0%} of its samples pinned at the top or bottom of its range (over-range?)")
               for k, v in sorted(self._pinned.items()) if v > self.share * self._n]
        self._pinned, self._n = {}, 0
        return out
