"""What the dashboard knows of the fleet, kept from the daemon's (or replay's) blocks and outputs.

:class:`FleetView` hears what a :class:`~monitor.live.sinks.Sink` hears: per block it stores a
reference and two numbers, per output a few fields, under a lock held for
microseconds. The pages read :meth:`FleetView.rows` (every screen, worst first)
and :meth:`FleetView.detail` (one screen) from the server's own thread.

>>> rows = [{"id": "a", "level": None, "state": "healthy", "health": 1.0},
...         {"id": "b", "level": "alarm", "state": "faulty", "health": 0.6},
...         {"id": "c", "level": None, "state": "faulty", "health": 0.93}]
>>> [r["id"] for r in sorted(rows, key=severity)]
['b', 'c', 'a']
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...constants import LEVELS
from ...physics.model import ScreenModel
from ...pipeline.config import MonitorConfig
from ...records import Alert, CentroidBlock, Features, Output
from ..supervise import MONITOR_ID
from .history import Trend
from .signals import SignalTail, ellipses, smoothed

__all__ = ["FleetView", "severity"]

ALERTS_KEPT = 50  # alert history per screen
STATES = ("faulty", "unknown", "healthy")  # worst first


def severity(row: dict[str, Any]) -> tuple[int, int, float, str]:
    """Sort key of a fleet row: the highest active alert level, then the state, then the health."""
    level = -1 - LEVELS.index(row["level"]) if row.get("level") in LEVELS else 0
    state = STATES.index(row["state"]) if row.get("state") in STATES else len(STATES)
    health = row["health"] if row.get("health") is not None else 1.0
    return level, state, health, row["id"]


def _r(v: float | None) -> float | None:
    """A fraction to 5 decimals (0.001 %): the fleet's snapshot stays small for hundreds of screens."""
    return None if v is None else round(v, 5)


@dataclass
class _Screen:
    trend: Trend = field(default_factory=Trend)
    tail: SignalTail = field(default_factory=SignalTail)
    alerts: deque[Alert] = field(default_factory=lambda: deque(maxlen=ALERTS_KEPT))
    active: dict[str, Alert] = field(default_factory=dict)  # by kind
    latest: Features | None = None
    last_data: float | None = None  # UNIX s (the sensor's clock) just after the last sample
    arrival: float = 0.0  # time.monotonic() of the last block


class FleetView:
    """Per-screen state for the pages; ``live``: ages from arrival (the daemon), else none (replay)."""

    def __init__(self, config: MonitorConfig | None = None, live: bool = True, max_screens: int = 2000,
                 forget_after_s: float = 3600.0):
        self.cfg = config or MonitorConfig()
        self.live, self.max_screens, self.forget_after_s = live, max_screens, forget_after_s
        self.healthy = ScreenModel(self.cfg.screen).harmonic()
        self.monitor_alerts: dict[str, Alert] = {}
        self._screens: dict[str, _Screen] = {}
        self._lock = threading.Lock()

    # --- the daemon's worker thread: keep these tiny ------------------------
    def _screen(self, sid: str) -> _Screen | None:
        s = self._screens.get(sid)
        if s is None and len(self._screens) < self.max_screens:
            s = self._screens[sid] = _Screen(arrival=time.monotonic())
        return s

    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        with self._lock:
            s = self._screen(block.screen_id)
            if s is not None:
                s.tail.add(block)
                s.last_data, s.arrival = block.t_end, time.monotonic()

    def on_outputs(self, outputs: Sequence[Output]) -> None:
        with self._lock:
            for o in outputs:
                if isinstance(o, Alert) and o.screen_id == MONITOR_ID:
                    self._note(self.monitor_alerts, o)
                    continue
                s = self._screen(o.screen_id)
                if s is None:
                    continue
                if isinstance(o, Features):
                    s.latest = o
                    s.trend.add((o.time, _r(o.health), _r(o.health_sigma), _r(o.health_paper), _r(o.mass_factor)))
                else:
                    s.alerts.append(o)
                    self._note(s.active, o)

    @staticmethod
    def _note(active: dict[str, Alert], a: Alert) -> None:
        if a.active:  # by slot, as the pipeline keeps them: one sensor's clear leaves another's fault
            active[a.slot] = a
        else:
            active.pop(a.slot, None)

    # --- the server's thread --------------------------------------------------
    def _row(self, sid: str, s: _Screen, now: float) -> dict[str, Any]:
        f = s.latest
        levels = [str(a.level) for a in s.active.values()]
        row: dict[str, Any] = {
            "id": sid, "state": str(f.state) if f else "no data", "reason": f.reason if f else "",
            "location": f.location if f else None, "side": str(f.side) if f and f.side else None,
            "health": _r(f.health) if f else None, "health_sigma": _r(f.health_sigma) if f else None,
            "health_paper": _r(f.health_paper) if f else None, "location_paper": f.location_paper if f else None,
            "mass_factor": _r(f.mass_factor) if f else None, "time": f.time if f else None,
            "level": max(levels, key=LEVELS.index) if levels else None, "alerts": sorted({str(a.kind) for a in s.active.values()}),
            "last_data": s.last_data, "age_s": round(now - s.arrival, 1) if self.live else None}
        return row

    def rows(self) -> list[dict[str, Any]]:
        """Every screen, worst first (alert level, state, health); silent ones forgotten when live."""
        now = time.monotonic()
        with self._lock:
            if self.live:
                for sid in [k for k, s in self._screens.items() if now - s.arrival > self.forget_after_s]:
                    del self._screens[sid]
            rows = [self._row(sid, s, now) for sid, s in self._screens.items()]
        return sorted(rows, key=severity)

    def fleet(self) -> dict[str, Any]:
        """The fleet page's snapshot: rows and the daemon's own active alerts."""
        rows = self.rows()
        with self._lock:
            mine = [a.to_dict() for a in self.monitor_alerts.values()]
        return {"rows": rows, "monitor_alerts": mine, "live": self.live}

    def detail(self, sid: str, since: float | None = None) -> dict[str, Any] | None:
        """One screen: its row, trend points after ``since``, alert history, smoothed signals, ellipses."""
        with self._lock:
            s = self._screens.get(sid)
            if s is None:
                return None
            row = self._row(sid, s, time.monotonic())
            trend, alerts = s.trend.points(since), [a.to_dict() for a in s.alerts]
            blocks, latest = list(s.tail.blocks), s.latest
        a, p = self.cfg.alerts, self.cfg.pipeline
        return {"row": row, "trend": trend, "alerts": alerts[::-1],
                "signals": smoothed(blocks, self.cfg.screen.drive_hz, p.kalman_bandwidth_hz),
                "ellipses": ellipses(latest, np.asarray(self.healthy)),
                "features": _summary(latest), "span_s": s.trend.span_s,
                "thresholds": {"warning": a.warning, "alarm": a.alarm, "critical": a.critical}}


def _summary(f: Features | None) -> dict[str, Any] | None:
    """The latest features the screen page lists (numbers and short texts only)."""
    if f is None:
        return None
    keys = ("time", "state", "reason", "frequency_hz", "location", "side", "health", "health_sigma",
            "health_paper", "location_paper", "mass_factor", "mass_factor_sigma", "force_scale", "force_scale_sigma",
            "evidence", "location_margin", "slope_theta_x_theta_z", "slope_theta_y_theta_z", "baseline",
            "misfit", "commissioning")
    d = f.to_dict()
    return {k: d[k] for k in keys}
