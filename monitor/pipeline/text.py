"""One-line texts of alerts and summaries, for logs and reports (pure: no I/O).

>>> from monitor.records import Alert
>>> format_alert(Alert("s1", 1765000012.34, "spring_fault", "alarm", True, "B", "feed", 0.6, "raised"))
'05:46:52.3         s1 spring_fault ALARM    raised'
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from ..records import Alert

__all__ = ["format_alert", "format_summary"]


def format_alert(a: Alert) -> str:
    """One readable line per alert (UTC time of day)."""
    when = time.strftime("%H:%M:%S", time.gmtime(a.time)) + f".{int(a.time * 10) % 10}"
    state = a.level.upper() if a.active else "CLEAR"
    return f"{when} {a.screen_id:>10} {a.kind:12} {state:8} {a.message}"


def format_summary(s: Mapping[str, Any], blocks: int) -> str:
    """The periodic one-line health summary of a screen (``s``: :meth:`monitor.Pipeline.summary`)."""
    if s["state"] == "faulty":
        body = f"FAULTY group {s['location']} ({s['side']}) health {s['health']:.0%}"
    elif s["state"] == "healthy":
        body = f"healthy (health {s['health']:.0%})"
    else:
        body = "unknown (not enough steady running yet)"
    paper = f", paper Eq.13 {s['health_paper']:.0%}" if s.get("health_paper") is not None else ""
    return f"{s['screen_id']:>10}: {body}{paper}; {s['alerts']} alert(s), {blocks} blocks"
