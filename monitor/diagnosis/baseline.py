"""The healthy baseline of a screen: from the model, or learned while commissioning.

The paper's side rule compares θz_pp with the healthy screen's. By default that
reference is the model's (Table 1 conditions). With ``mode = "learn"`` the
first ``commissioning_s`` seconds of steady, healthy running are averaged
instead; a window the model-based estimator calls faulty aborts the learning,
so a baseline is never learned from a screen that is already faulty. Saving a
learned baseline and loading it after a restart is the caller's (see
:mod:`monitor.io.baseline_store`); nothing here touches files.

>>> b = Baseline(BaselineSource.MODEL, 2.69e-4)
>>> Baseline.from_json(b.to_json()) == b
True
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from ..constants import BaselineSource, State

__all__ = ["Baseline", "BaselineLearner"]


@dataclass(frozen=True)
class Baseline:
    source: BaselineSource
    theta_z_pp: float  # rad, healthy θz peak-to-peak
    learned_from_s: float = 0.0  # seconds of steady healthy running averaged
    learned_at: float | None = None  # UNIX time the learning finished

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "Baseline":
        d = json.loads(text)
        return cls(BaselineSource(str(d["source"])), float(d["theta_z_pp"]), float(d.get("learned_from_s", 0.0)),
                   d.get("learned_at"))


class BaselineLearner:
    """Averages θz_pp of steady healthy hops until ``commissioning_s`` of them are in."""

    def __init__(self, commissioning_s: float, hop_s: float):
        self.needed, self.hop_s = commissioning_s, hop_s
        self.total = 0.0
        self.seconds = 0.0
        self.aborted = ""  # why learning stopped without a baseline

    def update(self, time: float, state: str, theta_z_pp: float) -> Baseline | None:
        """Feed one hop; returns the baseline once learned."""
        if self.aborted or state == State.UNKNOWN:
            return None
        if state == State.FAULTY:
            self.aborted = "the screen looked faulty during commissioning"
            return None
        self.total += theta_z_pp * self.hop_s
        self.seconds += self.hop_s
        if self.seconds >= self.needed:
            return Baseline(BaselineSource.LEARNED, self.total / self.seconds, self.seconds, time)
        return None
