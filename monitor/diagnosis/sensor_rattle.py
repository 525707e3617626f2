"""A loose sensor: one that rattles against its seat, in every cycle of the speed.

A rigid box at its running speed makes next to nothing far above it; a loose sensor lifts off its
seat on every upstroke and lands with an impact, so it reads ``RATTLE``× the others' energy there (and
over ``RATTLE_FLOOR`` m/s² RMS) in its typical cycle: the median of the verdict's cycles, each as its
energy per sample. A knock (a rock striking near a sensor) strikes in a few cycles and leaves the
median as it was; weighed over the whole verdict's energy, knocks every 1.3 s had read as a rattle. A sensor
left out is not taken back while it rattles (:func:`rattling`): the rigid band it is judged in then does not
show a rattle, and a loose sensor went back into the fusion five verdicts after it was left out, again and again.

>>> quiet, loose = [np.full(16, 1e-4)], [np.full(16, 0.5)]
>>> knocked = [np.r_[np.full(15, 1e-4), 400.0]]     # one knock in 16 cycles
>>> name, times = rattler({"a": loose, "b": quiet, "c": quiet, "d": quiet}, {"a", "b", "c", "d"}, 1000)
>>> name, round(times)
('a', 71)
>>> rattler({"a": knocked, "b": quiet, "c": quiet}, {"a", "b", "c"}, 1000) is None
True
>>> rattling({"a": loose, "b": quiet, "c": quiet}, "a", 1000), rattling({"a": knocked, "b": quiet, "c": quiet}, "a", 1000)
(True, False)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence, Set

import numpy as np

__all__ = ["RATTLE", "RATTLE_FLOOR", "rattler", "rattling"]

RATTLE, RATTLE_FLOOR = 100.0, 0.1  # a rattle: energy far above the speed × the others' median, and over m/s² RMS


def rattler(cycles: Mapping[str, Sequence[np.ndarray]], good: Set[str], n: int) -> tuple[str, float] | None:
    """The good sensor that rattles in a verdict of ``n`` samples and how many times the others' RMS
    far above the speed it reads (``cycles``: per present sensor, its blocks' energies per sample in
    each cycle); None when none does, or fewer than three sensors leave no others to hold it against."""
    hf = _typical(cycles, n)
    k = max((k for k in hf if k in good), key=hf.__getitem__, default=None)
    return None if k is None else _against(hf, k, n)


def rattling(cycles: Mapping[str, Sequence[np.ndarray]], name: str, n: int) -> bool:
    """Whether sensor ``name`` (good or left out) rattles in a verdict of ``n`` samples (as :func:`rattler`)."""
    hf = _typical(cycles, n)
    return name in hf and _against(hf, name, n) is not None


def _typical(cycles: Mapping[str, Sequence[np.ndarray]], n: int) -> dict[str, float]:
    """Per sensor with a whole cycle in the verdict: its typical cycle's energy per sample, × ``n``."""
    return {k: float(np.median(c)) * n for k, v in cycles.items() if (c := np.concatenate(v)).size}


def _against(hf: Mapping[str, float], k: str, n: int) -> tuple[str, float] | None:
    """Sensor ``k`` and its typical energy far above the speed over the others' median one's, if it rattles."""
    if len(hf) < 3:
        return None
    median = sorted(v for name, v in hf.items() if name != k)[(len(hf) - 1) // 2]
    if hf[k] < RATTLE_FLOOR**2 * 3 * n or hf[k] < RATTLE * median:
        return None
    return k, math.sqrt(hf[k] / max(median, 1e-300))
