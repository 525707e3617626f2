"""The healthy baseline of a screen: from the model, or learned while commissioning.

The paper's side rule compares θz_pp with the healthy screen's. By default that
reference is the model's (Table 1 conditions). With ``mode = "learn"`` the
first ``commissioning_s`` seconds of steady, healthy running are averaged
instead; a window the model-based estimator calls faulty aborts the learning,
so a baseline is never learned from a screen that is already faulty. A
learned baseline is saved per screen by a :class:`BaselineStore` and loaded
again after a restart.

>>> b = Baseline("model", 2.69e-4)
>>> Baseline.from_json(b.to_json()) == b
True
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from .contract import valid_screen_id


@dataclass(frozen=True)
class Baseline:
    source: str  # "model" or "learned"
    theta_z_pp: float  # rad, healthy θz peak-to-peak
    learned_from_s: float = 0.0  # seconds of steady healthy running averaged
    learned_at: float | None = None  # UNIX time the learning finished

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "Baseline":
        d = json.loads(text)
        return cls(str(d["source"]), float(d["theta_z_pp"]), float(d.get("learned_from_s", 0.0)),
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
        if self.aborted or state == "unknown":
            return None
        if state == "faulty":
            self.aborted = "the screen looked faulty during commissioning"
            return None
        self.total += theta_z_pp * self.hop_s
        self.seconds += self.hop_s
        if self.seconds >= self.needed:
            return Baseline("learned", self.total / self.seconds, self.seconds, time)
        return None


class BaselineStore:
    """Learned baselines as ``<dir>/<screen_id>.baseline.json``."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)

    def _path(self, screen_id: str) -> Path:
        if not valid_screen_id(screen_id):
            raise ValueError(f"invalid screen id {screen_id!r}")
        return self.dir / f"{screen_id}.baseline.json"

    def load(self, screen_id: str) -> Baseline | None:
        try:
            return Baseline.from_json(self._path(screen_id).read_text())
        except FileNotFoundError:
            return None
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"unreadable baseline for {screen_id}: {exc}") from exc

    def save(self, screen_id: str, baseline: Baseline) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self._path(screen_id).with_suffix(".tmp")
        tmp.write_text(baseline.to_json())
        tmp.replace(self._path(screen_id))
