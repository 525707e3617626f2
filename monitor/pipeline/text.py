"""One-line texts of alerts and summaries, for logs and reports (pure: no I/O).

>>> from monitor.records import Alert
>>> format_alert(Alert("s1", 1765000012.34, "spring_fault", "alarm", True, "B", "feed", 0.6, "raised"))
'05:46:52.3         s1 spring_fault ALARM    raised'
>>> s = {"screen_id": "s1", "state": "healthy", "health": 0.99, "alerts": 0}
>>> format_summary(s, 600, "motion does not fit the model (40 %)")
'        s1: healthy (health 99%); at the last hop unknown: motion does not fit the model (40 %); 0 alert(s), 600 blocks'
>>> format_summary({**s, "state": "unknown"}, 600, "sensors: a, b left of 3")
'        s1: unknown (sensors: a, b left of 3); 0 alert(s), 600 blocks'
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from ..constants import State
from ..records import Alert, Features

__all__ = ["format_alert", "format_summary", "unknown_reason"]


def format_alert(a: Alert) -> str:
    """One readable line per alert (UTC time of day)."""
    when = time.strftime("%H:%M:%S", time.gmtime(a.time)) + f".{int(a.time * 10) % 10}"
    state = a.level.upper() if a.active else "CLEAR"
    return f"{when} {a.screen_id:>10} {a.kind:12} {state:8} {a.message}"


def format_summary(s: Mapping[str, Any], blocks: int, unknown_now: str = "") -> str:
    """The periodic one-line health summary of a screen (``s``: :meth:`monitor.Pipeline.summary`);
    ``unknown_now``: why the last hop was unknown ("" when it was judged). The summary is of the last
    judged hops, so a screen that has since gone unknown says so beside it."""
    if s["state"] == "faulty":
        body = f"FAULTY group {s['location']} ({s['side']}) health {s['health']:.0%}"
    elif s["state"] == "healthy":
        body = f"healthy (health {s['health']:.0%})"
    else:
        body = f"unknown ({unknown_now or 'not enough steady running yet'})"
    paper = f", paper Eq.13 {s['health_paper']:.0%}" if s.get("health_paper") is not None else ""
    now = f"; at the last hop unknown: {unknown_now}" if unknown_now and s["state"] != "unknown" else ""
    return f"{s['screen_id']:>10}: {body}{paper}{now}; {s['alerts']} alert(s), {blocks} blocks"


def unknown_reason(latest: Features | None) -> str:
    """Why the last hop ``latest`` was unknown; "" when it was judged (or there was none)."""
    return latest.reason if latest is not None and latest.state == State.UNKNOWN else ""
