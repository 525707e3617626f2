"""Replay output: the contract's JSON Lines, or a report for people."""

from __future__ import annotations

import json
import time

from monitor.errors import ConfigError
from monitor.io.replay import ReplayResult
from monitor.live.subset import continuous_screens
from monitor.pipeline.text import format_summary, unknown_reason

__all__ = ["json_lines", "text_report", "nothing_usable", "warnings_of"]


def json_lines(result: ReplayResult) -> list[str]:
    """Alerts in time order, then one summary per screen (``../shared/contract.md``)."""
    alerts = sorted(result.alerts, key=lambda a: a.time)
    lines = [json.dumps({"type": "alert", **a.to_dict()}) for a in alerts]
    return lines + [json.dumps(s) for s in result.summaries()]


def _utc(t: float) -> str:
    return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(t)) + f".{int(t * 10) % 10}"


def text_report(result: ReplayResult) -> str:
    out = []
    for f in result.files:
        if f.unread:
            out.append(f"{f.path}: NOT READ (not an MCAP file), skipped")
            continue
        state = "complete" if f.complete else "CUT SHORT"
        if f.damaged:
            state += f", {len(f.damaged)} DAMAGED CHUNK(S) SKIPPED"
        out.append(f"{f.path}: {f.blocks} blocks, {state}")
    for sid in result.screen_ids:
        st = result.snapshot(sid)
        s = result.pipeline.summary(sid)
        out += ["", format_summary(s, st.blocks, unknown_reason(st.latest))]
        first = st.t_first if st.t_first is not None else 0.0
        for a in (a for a in sorted(result.alerts, key=lambda a: a.time) if a.screen_id == sid):
            what = a.level.upper() if a.active else "clear"
            out.append(f"  {a.time - first:8.1f} s  {_utc(a.time)}  {a.kind:12} {what:8} {a.message}")
        if not any(a.screen_id == sid for a in result.alerts):
            out.append("  no alerts")
    warnings = warnings_of(result)
    if warnings:
        out += [""] + [f"warning: {w}" for w in warnings]
    return "\n".join(out)


def nothing_usable(result: ReplayResult) -> str | None:
    """Why the recordings gave nothing to analyse (no accepted block), or None."""
    if sum(f.blocks for f in result.files) > 0:
        return None
    names = ", ".join(str(f.path) for f in result.files)
    rej = result.pipeline.rejected
    if rej:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(rej.items()))
        return f"nothing usable in {names}: every block was rejected ({reasons})"
    unplaced = sum(f.unplaced for f in result.files)
    if unplaced:
        return (f"nothing usable in {names}: {unplaced} messages were on channels that only a damaged chunk "
                "defined (see the warnings), and no other block could be read")
    return f"nothing usable in {names}: no CentroidBlock on a .../<id>/centroid channel"


def warnings_of(result: ReplayResult) -> list[str]:
    """The replay's warnings, and per raw policy of the files (``monitor run --record-raw``) one line
    naming the screens whose raw blocks are there only around their alerts."""
    out = result.warnings()
    policies: dict[tuple[str, str], list[str]] = {}
    for f in result.files:
        if f.raw_policy:
            policies.setdefault((f.raw_policy.get("continuous", ""), f.raw_policy.get("ring_s", "?")), []).append(f.path.name)
    for (label, ring_s), names in policies.items():
        try:
            full = continuous_screens(label, "raw_policy")[1]
        except ConfigError:  # a foreign or damaged policy: every screen partial
            full = None
        partial = [sid for sid in result.screen_ids if full is None or not full(sid)]
        if partial:
            out.append(f"raw blocks of {', '.join(partial)} are partial in {', '.join(names)} (recorded with "
                       f"--record-raw {label}: only from {ring_s} s before to {ring_s} s after each alert)")
    return out
