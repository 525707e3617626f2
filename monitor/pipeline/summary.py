"""The summary policy: a screen's verdict from its recent judged hops (replay's ``summary`` line).

The summary takes the latest judged hop's verdict and averages the health over
the trailing hops of the same verdict whose health agrees with the latest (a
growing fault keeps only the recent ones); the paper's location is their
majority vote, its Eq. 13 health their mean.
"""

from __future__ import annotations

from collections import Counter, deque
from typing import Any

import numpy as np

from ..constants import State
from ..records import Features

__all__ = ["SummaryPolicy", "SUMMARY_HOPS"]

SUMMARY_HOPS = 30  # the summary averages the last this-many judged hops of the same verdict


class SummaryPolicy:
    """Keeps the last ``SUMMARY_HOPS`` judged hops of one screen."""

    def __init__(self, screen_id: str):
        self.screen_id = screen_id
        self.history: deque[Features] = deque(maxlen=SUMMARY_HOPS)

    def reset(self) -> None:
        self.history.clear()

    def update(self, f: Features) -> None:
        if f.state != State.UNKNOWN:
            self.history.append(f)

    def get(self) -> list[Features]:
        """The trailing hops the summary is made of, newest first."""
        if not self.history:
            return []
        last = self.history[-1]
        tol = max(3 * (last.health_sigma or 0.0), 0.01)
        same = []
        for f in reversed(self.history):
            if (f.state != last.state or f.location != last.location or f.health is None or last.health is None
                    or abs(f.health - last.health) > tol):
                break
            same.append(f)
        return same

    def summary(self, alerts_raised: int) -> dict[str, Any]:
        """The contract's ``summary`` object (``alerts``: alerts raised so far)."""
        base: dict[str, Any] = {"type": "summary", "screen_id": self.screen_id, "state": "unknown",
                                "location": None, "side": None, "health": None, "health_paper": None,
                                "alerts": alerts_raised, "location_paper": None}
        same = self.get()
        if not same:
            return base
        last = same[0]
        hp = [f.health_paper for f in same if f.health_paper is not None]
        votes = Counter(f.location_paper for f in same if f.location_paper)
        base.update(state=str(last.state), location=last.location, side=None if last.side is None else str(last.side),
                    health=round(float(np.asarray([f.health for f in same], dtype=float).mean()), 4),
                    health_paper=round(float(np.mean(hp)), 4) if hp else None,
                    location_paper=votes.most_common(1)[0][0] if votes else None)
        return base
