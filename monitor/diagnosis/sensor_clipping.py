"""A sensor that clips: its readings pinned at the top or bottom of its range.

An accelerometer driven past its range (or a saturated input stage) reads its full-scale value for as
long as the motion is beyond it: flat tops, the same value sample after sample at the block's
extreme. It misses the rigid motion of the others by a few per cent only (its peaks are cut), which
on four coplanar sensors cannot be told from its neighbour's, so it is named by its flat tops:
:func:`pinned` counts, per sensor, the samples of its most pinned axis that equal that axis's
maximum or minimum in the block (three or more alike: a real signal's extreme is one sample, and noise
does not repeat it), and more than the next value in holds (a coarse ADC's steps repeat every value,
the extremes fewer times than the next); :func:`clipping` names the sensor pinned in more than ``share`` of
the samples of a verdict (the sensor check's, :mod:`.sensor_check`, which sums :func:`pinned` per block). A sensor that reads one value throughout (dead), or from some sample to the
block's end (dying), is not pinned, nor a quiet axis reading its usual value (its mean).

>>> x = np.sin(np.linspace(0.0, 20.0, 1000))
>>> data = np.stack([np.stack([x, x, x]), np.stack([x, np.clip(x, -2.0, 0.8), x])])
>>> pinned(data).tolist()
[0, 192]
>>> clipping(dict(zip("ab", pinned(data).tolist())), 1000), clipping({"a": 40}, 1000)
(('b', 'clips: 19% of its samples pinned at the top or bottom of its range (over-range?)'), None)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["pinned", "clipping", "PIN_SHARE"]

PIN_SHARE = 0.05  # of a verdict's samples pinned at an extreme: clipping
_ALIKE = 3  # samples at one extreme before they count as pinned
_OUT = 0.25  # of the axis's range: how far beyond its mean a rail is (a quiet axis's value is not)
_OVER_NEXT = 3  # and this many times those at the next value in (a sine's crest on an ADC step: under 2.5)


def pinned(data: np.ndarray) -> np.ndarray:
    """(N,): per sensor of ``data`` (N, 3, n), the samples of its most pinned axis at that axis's max or min.

    An extreme counts when ``_ALIKE`` samples or more share it and at least ``_OVER_NEXT`` times as many as
    share the next value in from it: a rail holds the motion beyond it, while a coarse ADC's top step holds
    only a peak's crest, fewer samples than the step below it on the way up (a quiet axis's noise over
    three steps: most on the middle one). A rail is left again: a run that reaches the block's first or
    last sample is not counted (a sensor that dies, reading zero or one value from then on, is no rail),
    nor is an axis that reads one value throughout (dead), nor a value within ``_OUT`` of the axis's range
    from its mean (a quiet axis on a coarse ADC reads 0 but for a few noise steps: those are its extremes).
    """
    return (_at_extreme(data, 1.0) + _at_extreme(data, -1.0)).max(axis=1)


def _at_extreme(data: np.ndarray, sign: float) -> np.ndarray:
    """(N, 3): per axis, the samples pinned at its max (``sign`` 1) or min (-1), as :func:`pinned` counts them."""
    x = sign * data
    top = x.max(axis=2, keepdims=True)
    at = x == top
    if not (at.sum(axis=2) >= _ALIKE).any():  # the common block: every extreme one sample, nothing pinned
        return np.zeros(data.shape[:2], dtype=np.int64)
    edge = np.cumprod(at, axis=2, dtype=bool) | np.cumprod(at[..., ::-1], axis=2, dtype=bool)[..., ::-1]
    at_top = (at & ~edge).sum(axis=2)  # a run to the block's first or last sample: a sensor dying, maybe
    below = np.where(x < top, x, -np.inf).max(axis=2, keepdims=True)  # the next value in (-inf: none)
    at_below = ((x == below) & np.isfinite(below)).sum(axis=2)
    bottom, mean = x.min(axis=2), x.mean(axis=2)
    beyond = top[..., 0] - mean > _OUT * (top[..., 0] - bottom)  # the axis's usual value is no rail
    rail = (at_top >= _ALIKE) & (at_top >= _OVER_NEXT * at_below) & np.isfinite(below[..., 0]) & beyond
    return np.where(rail, at_top, 0)


def clipping(pinned: Mapping[str, float], n: int, share: float = PIN_SHARE) -> tuple[str, str] | None:
    """The sensor most pinned in a verdict of ``n`` samples (``pinned``: per sensor, its samples at a rail,
    summed) and why it is left out, if that is more than ``share`` of them; None else."""
    k = max(pinned, key=pinned.__getitem__, default=None)
    if k is None or pinned[k] <= share * n:
        return None
    return k, f"clips: {pinned[k] / n:.0%} of its samples pinned at the top or bottom of its range (over-range?)"
