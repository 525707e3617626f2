"""Names every layer shares: channels, spring groups, sides, levels, states, alert kinds.

This module imports nothing of the project. The enumerations are ``StrEnum``:
each member *is* its string, so it compares equal to, formats as, serialises
(``json.dumps``) as and even reprs as its value.

>>> import json
>>> json.dumps({"state": State.FAULTY, "level": Level.ALARM})
'{"state": "faulty", "level": "alarm"}'
>>> SIDE["B"], valid_screen_id("s-1_A"), valid_screen_id("a b")
('feed', True, False)
"""

from __future__ import annotations

import re
from enum import StrEnum
from typing import TypeGuard

__all__ = ["MONITOR_ID", "OWN_ID_REFUSED", "CHANNELS", "GROUPS", "SIDE", "LEVELS", "SCREEN_ID", "State", "Level", "AlertKind", "Side",
           "BaselineSource", "valid_screen_id", "MAX_POSITION_M", "SENSITIVITY_RANGE"]

CHANNELS = ("x", "y", "z", "theta_x", "theta_y", "theta_z")  # q: m, m, m, rad, rad, rad
GROUPS = ("A", "B", "C", "D")  # spring groups: A, B at the feed end; C, D at the discharge end
LEVELS = ("warning", "alarm", "critical")  # alert levels, mildest first
SCREEN_ID = re.compile(r"[A-Za-z0-9_-]{1,64}")  # the contract's screen id alphabet
MAX_POSITION_M = 50.0  # a sensor further from the centroid is not on a screen box
SENSITIVITY_RANGE = (0.5, 2.0)  # an accelerometer axis's actual ÷ nominal sensitivity, beyond it a wrong unit


class _Name(StrEnum):
    """A StrEnum that also reprs as its plain value (so lists and dicts of them print as strings)."""

    def __repr__(self) -> str:
        return repr(self.value)


class State(_Name):
    """The verdict on one analysis window."""

    HEALTHY = "healthy"
    FAULTY = "faulty"
    UNKNOWN = "unknown"


class Level(_Name):
    """Alert levels (health at or below a threshold)."""

    WARNING = "warning"
    ALARM = "alarm"
    CRITICAL = "critical"


class AlertKind(_Name):
    SPRING_FAULT = "spring_fault"
    SENSOR_STALE = "sensor_stale"
    SENSOR_FAULT = "sensor_fault"
    RECORDER_FAILED = "recorder_failed"  # on <prefix>/_monitor/alerts: the recording stopped
    OVERLOAD = "overload"  # on <prefix>/_monitor/alerts: some screens are shed (live/overload.py)
    NOT_MONITORED = "not_monitored"  # a screen shed: its blocks are turned away, not analysed


class Side(_Name):
    FEED = "feed"
    DISCHARGE = "discharge"


class BaselineSource(_Name):
    MODEL = "model"
    LEARNED = "learned"


SIDE: dict[str, Side] = {"A": Side.FEED, "B": Side.FEED, "C": Side.DISCHARGE, "D": Side.DISCHARGE}


MONITOR_ID = "_monitor"  # the "screen id" of the monitor's own alerts: <prefix>/_monitor/alerts
OWN_ID_REFUSED = f"{MONITOR_ID} is the monitor's own id, never a screen's"  # why a block or an option naming it is refused


def valid_screen_id(value: object) -> TypeGuard[str]:
    """True for a string of 1-64 of A-Z a-z 0-9 _ - (the contract's screen id)."""
    return isinstance(value, str) and SCREEN_ID.fullmatch(value) is not None


