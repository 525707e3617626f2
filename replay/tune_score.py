"""Scoring alert settings against ground truth, and the choice that cannot make monitoring worse.

>>> from monitor.records import Alert
>>> a = lambda t, level: Alert("f", t, "spring_fault", level, True, "B", None, 0.6, "")
>>> r = score([(Truth("f", "B", 100.0, 0.5, healthy_hours=0.25), [a(110, "warning"), a(120, "alarm")])])
>>> r["levels"], r["delays_s"], r["mean_delay_s"]
(['alarm'], [10.0], 10.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from monitor.constants import LEVELS
from monitor.errors import MonitorError
from monitor.records import Alert

__all__ = ["Truth", "truth_of", "score", "CannotTune", "level_rank", "admissible", "best", "choice_key", "SWEPT"]

SWEPT = ("warning", "alarm", "on_delay_s", "hysteresis")


class CannotTune(MonitorError):
    """The recordings cannot support a choice (no faulty recording, no healthy data)."""


@dataclass
class Truth:
    screen_id: str
    fault_group: str | None
    onset: float | None  # UNIX time the fault starts
    hours: float  # screen-hours of data
    healthy_hours: float | None = None  # hours before any fault and after its repair; None: all of a healthy
    # screen, none of a faulty
    clear: float | None = None  # UNIX time the fault is repaired (``clear_s``); an alert raised after it is false

    @property
    def healthy(self) -> float:
        if self.healthy_hours is not None:
            return self.healthy_hours
        return self.hours if self.fault_group is None else 0.0


def truth_of(meta: dict[str, str], t_first: float, t_last: float) -> Truth:
    group = meta.get("fault_group") or None
    if group is not None and float(meta.get("health", "1") or 1) >= 1.0:
        group = None
    t0 = float(meta.get("t0", t_first))
    onset = t0 + float(meta.get("onset_s", 0) or 0) if group else None
    clear = t0 + float(meta["clear_s"]) if group and meta.get("clear_s") not in (None, "", "None") else None
    hours = (t_last - t_first) / 3600
    healthy = hours if onset is None else min(max(onset - t_first, 0.0) / 3600, hours)
    if clear is not None:
        healthy = min(healthy + max(t_last - clear, 0.0) / 3600, hours)
    return Truth(meta["screen_id"], group, onset, hours, healthy, clear)


def level_rank(level: str | None) -> int:
    """0 for no alert, then warning < alarm < critical."""
    return 0 if level is None else LEVELS.index(level) + 1


def _starts(alerts: list[Alert]) -> list[Alert]:
    """The ``spring_fault`` alerts that start an episode (active after none was)."""
    out, active = [], False
    for a in (a for a in alerts if a.kind == "spring_fault"):
        if a.active and not active:
            out.append(a)
        active = a.active
    return out


def _on_fault(truth: Truth, a: Alert) -> bool:
    """An active alert after the onset (and before any repair) at the faulty group."""
    return bool(a.active and truth.fault_group and truth.onset is not None and a.time >= truth.onset
                and (truth.clear is None or a.time < truth.clear) and a.location == truth.fault_group)


def score(pairs: list[tuple[Truth, list[Alert]]]) -> dict[str, Any]:
    """Detection, level reached and delay per faulty screen; false alerts per screen- and healthy hour."""
    faulty = detected = false = 0
    delays: list[float] = []
    levels: list[str | None] = []
    delays_all: list[float | None] = []
    hours = sum(t.hours for t, _ in pairs)
    healthy = sum(t.healthy for t, _ in pairs)
    for truth, alerts in pairs:
        raised = _starts(alerts)
        good = [a for a in raised if _on_fault(truth, a)]
        false += len(raised) - 1 if good else len(raised)
        if truth.fault_group:
            faulty += 1
            on = [a for a in alerts if a.kind == "spring_fault" and _on_fault(truth, a)]
            levels.append(max((a.level for a in on), key=level_rank, default=None))
            delays_all.append(good[0].time - (truth.onset or 0.0) if good else None)
            if good:
                detected += 1
                delays.append(good[0].time - (truth.onset or 0.0))
    return {"detection_rate": detected / faulty if faulty else math.nan,
            "false_per_screen_hour": false / hours if hours else math.nan,
            "false_per_healthy_hour": false / healthy if healthy else math.nan,
            "mean_delay_s": sum(delays) / len(delays) if delays else math.nan,
            "detected": detected, "faulty_screens": faulty, "false_alerts": false,
            "screen_hours": hours, "healthy_hours": healthy, "levels": levels, "delays_s": delays_all}


def admissible(row: dict[str, Any], current: dict[str, Any]) -> bool:
    """No fault reaches a lower level under ``row`` than under ``current``."""
    return all(level_rank(a) >= level_rank(b) for a, b in zip(row["levels"], current["levels"], strict=True))


def _distance(row: dict[str, Any], current: dict[str, Any]) -> float:
    """How far a setting is from the current one (each swept value relative to its scale)."""
    scale = {"warning": 0.05, "alarm": 0.05, "on_delay_s": 2.0, "hysteresis": 0.02}
    return sum(abs(row[k] - current[k]) / scale[k] for k in SWEPT)


def choice_key(r: dict[str, Any], current: dict[str, Any]) -> tuple[float, ...]:
    """Most detected, fewest false alerts per healthy hour, quickest, highest levels, closest to ``current``."""
    delay = r["mean_delay_s"] if math.isfinite(r["mean_delay_s"]) else math.inf
    return (-r["detected"], r["false_per_healthy_hour"], round(delay, 6),
            -sum(level_rank(x) for x in r["levels"]), _distance(r, current))


def best(rows: list[dict[str, Any]], current: dict[str, Any]) -> dict[str, Any]:
    """The best admissible row by :func:`choice_key` (``current`` always qualifies)."""
    return min([current] + [r for r in rows if admissible(r, current)], key=lambda r: choice_key(r, current))
