"""Which of several sensors to blame when leaving out any one of them fits the others equally well.

Sensors on one plane fit equally well without any one of them for the axis normal to the plane; then
the one without which the screen rocks least is blamed (a screen's rocking is a few per cent of its
main motion: which end), then the one whose gravity and offset stand out from the others' (which one).

>>> import numpy as np
>>> g = np.array([0.0, -9.8, 0.0])
>>> dc = {"a": g, "b": g + 0.1, "c": np.zeros(3), "d": g - 0.1}  # c reads no gravity: a flipped or dead Y
>>> break_tie(["a", "c"], {"a": 0.5, "c": 0.4}, {k: 10 * v for k, v in dc.items()}, 10)
['c']
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

__all__ = ["break_tie", "DC_APART"]

DC_APART = 0.3  # m/s²: a sensor's gravity and offset this far from the others' tells it apart


def break_tie(ties: list[str], rocking: Mapping[str, float], dc: Mapping[str, np.ndarray], n: int) -> list[str]:
    """Among ``ties``: those without which the others rock least (``rocking``, summed), then the one whose
    DC (``dc``, m/s² × ``n`` samples summed) stands out."""
    if len(ties) > 1:
        least = min(rocking.get(k, math.inf) for k in ties)
        ties = [k for k in ties if rocking.get(k, math.inf) <= 2.0 * least]
    if len(ties) > 1 and len(dc) > 2:  # a median of the others needs two others at least
        dev = {k: float(np.linalg.norm(dc[k] - np.median([v for m, v in dc.items() if m != k], axis=0))) / max(n, 1)
               for k in ties if k in dc}
        order = sorted(dev, key=dev.__getitem__, reverse=True)
        if len(order) > 1 and dev[order[0]] > DC_APART and dev[order[0]] > 2.0 * dev[order[1]]:
            ties = [order[0]]
    return ties
