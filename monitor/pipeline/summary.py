"""The summary policy: a screen's verdict from its recent judged hops (replay's ``summary`` line).

The summary takes the latest judged hop's verdict and averages the health over
the trailing hops of the same verdict whose health agrees with the latest (a
growing fault keeps only the recent ones); the paper's location is their
majority vote, its Eq. 13 health their mean. While a spring alert is still raised
at a group the latest hop does not call (a fault near a threshold, one hop judged
healthy), the summary is that group's latest faulty hops: it never says healthy
beside an active alarm.

>>> blank = dict.fromkeys(Features.__dataclass_fields__)
>>> blank.update(screen_id="s1", time=0.0, reason="", pp={}, phasor={}, noise_rms={}, baseline="model",
...              commissioning="", sensors={}, sensor_disagreement={}, group_health={})
>>> p = SummaryPolicy("s1")
>>> for state, loc, h in [("faulty", "D", 0.8), ("faulty", "D", 0.806), ("healthy", None, 1.0)]:
...     p.update(Features.from_dict({**blank, "state": state, "location": loc, "health": h}))
>>> p.summary(1)["state"], p.summary(1, held="D")["state"], p.summary(1, held="D")["health"]
('healthy', 'faulty', 0.803)
>>> for _ in range(40):  # long after D's last faulty hop, while its alert is held
...     p.update(Features.from_dict({**blank, "state": "healthy", "location": None, "health": 1.0}))
>>> p.summary(1, held="D")["state"], p.summary(1, held="D")["health"]
('faulty', 0.803)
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
    """Keeps the last ``SUMMARY_HOPS`` judged hops of one screen, and of its faulty hops the last as many
    per group (an alert held long after its group's last faulty hop still has them)."""

    def __init__(self, screen_id: str):
        self.screen_id = screen_id
        self.history: deque[Features] = deque(maxlen=SUMMARY_HOPS)
        self.faulty: dict[str, deque[Features]] = {}  # group: its latest faulty hops

    def reset(self) -> None:
        self.history.clear()
        self.faulty.clear()

    def update(self, f: Features) -> None:
        if f.state != State.UNKNOWN:
            self.history.append(f)
        if f.state == State.FAULTY and f.location is not None:
            self.faulty.setdefault(f.location, deque(maxlen=SUMMARY_HOPS)).append(f)

    def get(self, held: str | None = None) -> list[Features]:
        """The trailing hops the summary is made of, newest first; ``held``: the group of a spring alert
        still raised (see the module)."""
        hops = list(self.history)
        if held is not None and hops and not (hops[-1].state == State.FAULTY and hops[-1].location == held):
            hops = list(self.faulty.get(held, ())) or hops
        if not hops:
            return []
        last = hops[-1]
        tol = max(3 * (last.health_sigma or 0.0), 0.01)
        same = []
        for f in reversed(hops):
            if (f.state != last.state or f.location != last.location or f.health is None or last.health is None
                    or abs(f.health - last.health) > tol):
                break
            same.append(f)
        return same

    def summary(self, alerts_raised: int, held: str | None = None) -> dict[str, Any]:
        """The contract's ``summary`` object (``alerts``: alerts raised so far; ``held``: as for :meth:`get`)."""
        base: dict[str, Any] = {"type": "summary", "screen_id": self.screen_id, "state": "unknown",
                                "location": None, "side": None, "health": None, "health_paper": None,
                                "alerts": alerts_raised, "location_paper": None}
        same = self.get(held)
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
