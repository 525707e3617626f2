"""The fleet as a table, from the daemon's status replies (pure: no Zenoh, no clock).

One row per screen, worst first: an active alert's level (critical, alarm,
warning, then a stale sensor), then faulty before unknown before healthy, then
the lower health. The state, group and health ± σ are the latest window's, but
a screen the overloaded monitor sheds (its blocks turned away, not analysed) is
``SHED``, ranked as unknown; the age of the last data is the reply's ``data_age_s``
(by the monitor's own clock, whatever the sensor's says).

>>> ok = {"screen_id": "s2", "latest": {"time": 98.0, "state": "healthy", "location": None,
...       "health": 1.0, "health_sigma": 0.004}, "active_alerts": [], "blocks": 600, "rejected": {},
...       "stale": False, "data_age_s": 2.04, "monitor": {"received": 1200, "accepted": 1199, "dropped_queue_full": 0,
...       "worker_restarts": 0, "recording": True}}
>>> bad = {**ok, "screen_id": "s1", "rejected": {"bad_json": 1}, "latest": {**ok["latest"],
...        "state": "faulty", "location": "B", "health": 0.6, "health_sigma": 0.01},
...        "active_alerts": [{"kind": "spring_fault", "level": "alarm", "location": "B"}]}
>>> print(format_table([ok, bad]))
screen  state    group     health %  alert    last data  blocks  rejected
s1      FAULTY   B       60.0 ± 1.0  ALARM B  2.0 s ago     600         1
s2      healthy  -      100.0 ± 0.4  -        2.0 s ago     600         0
2 screens, 1 with an active alert; monitor: 1200 blocks received, 1199 accepted, 0 dropped (queue full), recording
>>> north = {**ok, "screen_id": "n1", "monitor": {**ok["monitor"], "screens": "n-$*"}}
>>> print(format_table([north, {**ok, "monitor": {**ok["monitor"], "screens": "s$*"}}]).splitlines()[-1])
2 screens, 0 with an active alert; 2 monitors (n-$*, s$*): 2400 blocks received, 2398 accepted, 0 dropped (queue full), recording
>>> [r["screen_id"] for r in worst_first([ok, bad])]
['s1', 's2']
>>> shed = {**ok, "screen_id": "s3", "shed": True, "latest": None, "blocks": 0, "monitor": {**ok["monitor"],
...         "shedding": {"keep": 0.5, "screens_shed": 1, "blocks_shed": 900}}}
>>> print(format_table([ok, shed]))
screen  state    group     health %  alert  last data  blocks  rejected
s3      SHED     -                -  -      2.0 s ago       0         0
s2      healthy  -      100.0 ± 0.4  -      2.0 s ago     600         0
2 screens, 0 with an active alert; monitor: 1200 blocks received, 1199 accepted, 0 dropped (queue full), recording; OVERLOADED: 1 screen shed (900 blocks turned away)
>>> both = format_table([ok, {**ok, "monitor": {**ok["monitor"], "screens": "s$*"}}]).splitlines()
>>> len(both), both[-1]
(4, 'WARNING: 1 screen served by more than one monitor (overlapping --screens): s2; each is analysed, and alerts, in every one of them')
>>> turns = {**shed, "monitor": {**shed["monitor"], "shedding": {**shed["monitor"]["shedding"], "turn_s": 60.0}}}
>>> print(format_table([ok, turns]).splitlines()[-1].split("; ")[-1])
OVERLOADED: 1 screen analysed in turns (900 blocks turned away)
>>> kept = {**turns["monitor"]["shedding"], "commissioning": ["s2"]}
>>> print(format_table([ok, {**turns, "monitor": {**turns["monitor"], "shedding": kept}}]).splitlines()[-1].split("; ")[-1])
OVERLOADED: 1 screen analysed in turns (900 blocks turned away), kept while commissioning: s2
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from ..constants import LEVELS

__all__ = ["worst_first", "format_table", "format_age", "COLUMNS"]

Status = Mapping[str, Any]
COLUMNS = ("screen", "state", "group", "health %", "alert", "last data", "blocks", "rejected")
RIGHT = {"health %", "last data", "blocks", "rejected"}  # numbers are right-aligned
STATE_RANK = {"faulty": 0, "unknown": 1, "healthy": 2}


def _latest(s: Status) -> Mapping[str, Any]:
    return s.get("latest") or {}


def _alert_rank(s: Status) -> int:
    """0 critical, 1 alarm, 2 warning, 3 a stale sensor, 4 none."""
    ranks = [len(LEVELS) - 1 - LEVELS.index(a["level"]) for a in s.get("active_alerts", [])
             if a.get("kind") == "spring_fault" and a.get("level") in LEVELS]
    return min(ranks, default=len(LEVELS) if s.get("stale") else len(LEVELS) + 1)


def _sort_key(s: Status) -> tuple[int, int, float, str]:
    latest = _latest(s)
    health = latest.get("health")
    return (_alert_rank(s), 1 if s.get("shed") else STATE_RANK.get(str(latest.get("state")), 1),
            1.0 if health is None else float(health), str(s.get("screen_id")))


def worst_first(statuses: Sequence[Status]) -> list[Status]:
    """The replies sorted with the screen that most needs a look first."""
    return sorted(statuses, key=_sort_key)


def format_age(seconds: float) -> str:
    """``2.0 s ago``, ``1.2 min ago``, ``2.0 h ago``.

    >>> format_age(0.04), format_age(75), format_age(7200)
    ('0.0 s ago', '1.2 min ago', '2.0 h ago')
    """
    if seconds < 60:
        return f"{seconds:.1f} s ago"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min ago"
    return f"{seconds / 3600:.1f} h ago"


def _alert_text(s: Status) -> str:
    active = s.get("active_alerts", [])
    faults = sorted((a for a in active if a.get("kind") == "spring_fault"), key=lambda a: -LEVELS.index(a["level"]))
    words = [f"{a['level'].upper()} {a.get('location') or ''}".strip() for a in faults[:1]]
    if s.get("stale") or any(a.get("kind") == "sensor_stale" for a in active):
        words.append("STALE")
    return ", ".join(words) or "-"


def _health_text(latest: Mapping[str, Any]) -> str:
    h, sig = latest.get("health"), latest.get("health_sigma")
    if h is None:
        return "-"
    return f"{100 * h:.1f} ± {100 * sig:.1f}" if sig is not None else f"{100 * h:.1f}"


def _row(s: Status) -> list[str]:
    latest = _latest(s)
    state = "shed" if s.get("shed") else str(latest.get("state") or "no data")
    age = s.get("data_age_s")
    return [str(s.get("screen_id")), state.upper() if state in ("faulty", "shed") else state,
            str(latest.get("location") or "-") if state == "faulty" else "-", _health_text(latest),
            _alert_text(s), "-" if age is None else format_age(float(age)),
            str(s.get("blocks", 0)), str(sum(s.get("rejected", {}).values()))]


def _daemon(screens: object, worker: object) -> str:
    """A daemon in the footer: its ``--screens``, and which worker of ``--workers N`` it is (if one of several)."""
    return str(screens) + ("" if worker == "1/1" else f" worker {worker}")


def _footer(statuses: Sequence[Status], once: Sequence[Status]) -> str:
    n = len(once)
    alerted = sum(1 for s in once if s.get("active_alerts"))
    text = f"{n} screen{'s' if n != 1 else ''}, {alerted} with an active alert"
    daemons = {(m.get("screens"), m.get("worker", "1/1")): m for s in statuses if (m := s.get("monitor"))}
    if daemons:
        ms = list(daemons.values())
        total = {k: sum(m.get(k, 0) for m in ms) for k in ("received", "accepted", "dropped_queue_full",
                                                             "worker_restarts")}
        off = [str(m.get("screens", "")) for m in ms if not m.get("recording")]
        who = "monitor" if len(ms) == 1 else f"{len(ms)} monitors ({', '.join(_daemon(*k) for k in daemons)})"
        text += (f"; {who}: {total['received']} blocks received, {total['accepted']} accepted, "
                 f"{total['dropped_queue_full']} dropped (queue full), "
                 + ("recording" if not off else "NOT recording" if len(off) == len(ms) else
                    f"NOT recording: {', '.join(off)}"))
        if total["worker_restarts"]:
            text += f", worker restarted {total['worker_restarts']} time(s)"
        shedding = [m["shedding"] for m in ms if m.get("shedding")]
        if (shed := sum(x.get("screens_shed", 0) for x in shedding)):
            how = "analysed in turns" if any(x.get("turn_s") for x in shedding) else "shed"
            text += (f"; OVERLOADED: {shed} screen{'s' if shed != 1 else ''} {how} "
                     f"({sum(x.get('blocks_shed', 0) for x in shedding)} blocks turned away)")
            if (kept := sorted({sid for x in shedding for sid in x.get("commissioning", [])})):
                text += f", kept while commissioning: {', '.join(kept)}"
    return text


def format_table(statuses: Sequence[Status]) -> str:
    """The table (header, one row per screen worst first, a footer line of the monitors' counters,
    summed over the daemons that answered: one per ``--screens`` share and worker process). A screen that
    more than one daemon answered for (overlapping ``--screens``) has one row, and the last line names it."""
    once = list({s.get("screen_id"): s for s in reversed(statuses)}.values())[::-1]  # each screen's first reply
    rows = [list(COLUMNS)] + [_row(s) for s in worst_first(once)]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    lines = ["  ".join(cell.rjust(w) if col in RIGHT else cell.ljust(w)
                       for cell, w, col in zip(r, widths, COLUMNS)).rstrip() for r in rows]
    return "\n".join([*lines, _footer(statuses, once)] + _served_twice(statuses))


def _served_twice(statuses: Sequence[Status]) -> list[str]:
    """A warning line naming the screens more than one daemon answered for (none: no line)."""
    twice = sorted(str(sid) for sid, n in Counter(s.get("screen_id") for s in statuses).items() if n > 1)
    if not twice:
        return []
    names = ", ".join(twice[:10]) + (f", ... ({len(twice) - 10} more)" if len(twice) > 10 else "")
    return [f"WARNING: {len(twice)} screen{'s' if len(twice) != 1 else ''} served by more than one monitor "
            f"(overlapping --screens): {names}; each is analysed, and alerts, in every one of them"]
