"""Alerts that do not chatter: levels with on-delay, hysteresis and a clear delay.

Each hop gives a decision (state, location, health) at a sample time. The
level it asks for is the worst threshold the health is at or below
(``critical`` ≤ 0.20, the paper's replacement limit; ``alarm`` ≤ 0.70;
``warning`` ≤ 0.90 by default). A level is raised, or raised further, only
after it has been asked for continuously for ``on_delay_s``; it is lowered or
cleared only after the health has stayed above its threshold plus
``hysteresis`` for ``clear_delay_s``. ``unknown`` windows (start-up, stops)
neither raise nor clear. Times are the samples' own times, so live and replay
agree.

>>> t = SpringFaultTracker("s1", AlertSettings(on_delay_s=2, clear_delay_s=2))
>>> [a.level for k in range(6) for a in t.update(float(k), "faulty", "B", 0.6)]
['alarm']
>>> [a.active for k in range(6, 12) for a in t.update(float(k), "healthy", None, 1.0)]
[False]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..constants import LEVELS, SIDE, AlertKind, Level, State
from ..errors import ConfigError
from ..records import Alert

__all__ = ["AlertSettings", "SpringFaultTracker"]


MAX_CLEAR_HEALTH = 0.99  # the health a warning clears above, at most: healthy springs' fitted health scatters ~1 %


@dataclass(frozen=True)
class AlertSettings:
    warning: float = 0.90  # health at or below: warning
    alarm: float = 0.70
    critical: float = 0.20  # the replacement limit
    on_delay_s: float = 5.0
    clear_delay_s: float = 10.0
    hysteresis: float = 0.03
    stale_after_s: float = 5.0  # no data for this long: sensor_stale

    def __post_init__(self) -> None:
        for name in ("warning", "alarm", "critical", "on_delay_s", "clear_delay_s", "hysteresis", "stale_after_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"[alerts] {name} must be a finite number, got {v!r}")
        if not 0 < self.critical < self.alarm < self.warning < 1:
            raise ConfigError(f"[alerts] need 0 < critical < alarm < warning < 1, got critical {self.critical!r}, "
                              f"alarm {self.alarm!r}, warning {self.warning!r}")
        for name in ("on_delay_s", "clear_delay_s"):
            if getattr(self, name) < 0:
                raise ConfigError(f"[alerts] {name} must be >= 0, got {getattr(self, name)!r}")
        if not 0 <= self.hysteresis <= 0.2:
            raise ConfigError(f"[alerts] hysteresis must be in 0..0.2, got {self.hysteresis!r}")
        if not self.warning + self.hysteresis <= MAX_CLEAR_HEALTH:  # else a repaired group (fitted ~1.0) holds it
            raise ConfigError(f"[alerts] warning + hysteresis must be at most {MAX_CLEAR_HEALTH:g} (a repaired "
                              f"group's fitted health, about 1.0, must clear a warning), got {self.warning!r} + "
                              f"{self.hysteresis!r}")
        if self.stale_after_s <= 0:
            raise ConfigError(f"[alerts] stale_after_s must be > 0, got {self.stale_after_s!r}")

    def threshold(self, level: str) -> float:
        """The health threshold of ``level`` (0..1)."""
        return {"warning": self.warning, "alarm": self.alarm, "critical": self.critical}[level]

    def level_for(self, health: float, margin: float = 0.0) -> Level | None:
        """Worst level whose threshold (+ margin) the health is at or below."""
        for level in reversed(LEVELS):
            if health <= self.threshold(level) + margin:
                return Level(level)
        return None


def _rank(level: str | None) -> int:
    return 0 if level is None else LEVELS.index(level) + 1


class SpringFaultTracker:
    """The ``spring_fault`` alert of one screen."""

    def __init__(self, screen_id: str, settings: AlertSettings):
        self.screen_id, self.s = screen_id, settings
        self.level: Level | None = None  # active level, None when clear
        self.location: str | None = None
        self._up_since: float | None = None  # when a higher level was first asked for
        self._down_since: float | None = None  # when a lower level was first allowed
        self._loc_since: float | None = None
        self.raised = 0  # alerts raised (not counting level changes and clears)

    @property
    def held_group(self) -> str | None:
        """The group of the raised spring alert (None: none raised)."""
        return None if self.level is None else self.location

    def fitted(self, group_health: Mapping[str, float]) -> float | None:
        """Of a hop's fitted health per group (``Features.group_health``), the raised alert's group's: what
        :meth:`update` takes as ``fitted`` (None: no alert raised, or that group not fitted)."""
        group = self.held_group
        return None if group is None else group_health.get(group)

    def update(self, time: float, state: str, location: str | None, health: float | None,
               fitted: float | None = None) -> list[Alert]:
        """Advance to one hop's decision; returns the alerts to send (usually none). ``fitted``: on a hop
        judged healthy, the health its fit gives the group of the raised alert (None: not known). Judged
        healthy for want of evidence (noise), such a hop still holds the alert while that health is within
        the hysteresis: a spring does not mend itself, so a clear needs the group's health back, not only
        a fault no longer told from noise (those clears made a fault near a threshold chatter)."""
        if state == State.UNKNOWN:
            return []
        s = self.s
        wanted = s.level_for(health) if state == State.FAULTY and health is not None else None
        # the health that judges the raised alert: a faulty hop's, or on a healthy hop its group's as fitted;
        # the level it still holds once hysteresis is granted to the current one
        judged = health if state == State.FAULTY else fitted
        held = s.level_for(judged, s.hysteresis) if judged is not None else None
        out: list[Alert] = []
        if _rank(wanted) > _rank(self.level):
            self._down_since = None
            self._up_since = time if self._up_since is None else self._up_since
            if time - self._up_since >= s.on_delay_s:
                first = self.level is None
                self.level, self.location = wanted, location
                self._up_since = None
                self.raised += first
                out.append(self._alert(time, True, health, "raised" if first else "raised to"))
            return out
        self._up_since = None
        if self.level is None:
            return out
        if _rank(held) < _rank(self.level):
            self._down_since = time if self._down_since is None else self._down_since
            if time - self._down_since >= s.clear_delay_s:
                self._down_since = None
                if held is None:
                    out.append(self._alert(time, False, health, "cleared"))
                    self.level, self.location = None, None
                else:
                    self.level = held
                    out.append(self._alert(time, True, judged, "lowered to"))
            return out
        self._down_since = None
        if state == State.FAULTY and location != self.location:
            self._loc_since = time if self._loc_since is None else self._loc_since
            if time - self._loc_since >= s.on_delay_s:
                self.location, self._loc_since = location, None
                out.append(self._alert(time, True, health, "moved to"))
        else:
            self._loc_since = None
        return out

    def _alert(self, time: float, active: bool, health: float | None, verb: str) -> Alert:
        loc = self.location
        side = SIDE[loc] if loc else None
        if active:
            msg = (f"spring group {loc} ({side} end) {verb} {self.level}: health {health:.0%}"
                   if verb != "moved to" else f"spring fault {verb} group {loc} ({side} end): health {health:.0%}")
            if self.level == "critical":
                msg += " - at the replacement limit, replace the springs"
        else:
            msg = f"spring fault {verb}" + (f": health {health:.0%}" if health is not None else "")
        return Alert(self.screen_id, time, AlertKind.SPRING_FAULT, self.level or Level.WARNING, active, loc, side,
                     None if health is None else round(float(health), 4), msg)
