"""The ``<prefix>/<id>/status`` and ``<prefix>/<id>/commission`` queryables of the monitor daemon, and
the status replies and summary lines they and its log give.

Of ``--workers N``, only the worker that serves a screen answers for it. A standby of a failover
group (:mod:`.failover`) answers neither; it restarts a commissioning
all the same, silently, so that it stays ready to take over.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import zenoh

from ..io.contract import key, screen_of_key
from ..pipeline.text import format_summary, unknown_reason
from .overload import shed_status
from .subset import share_of
from .supervise import counters_reply, data_age

if TYPE_CHECKING:
    from .daemon import Monitor

__all__ = ["answer_commission", "answer_status", "status_replies", "summary_lines"]

log = logging.getLogger("monitor.daemon")
JSON = zenoh.Encoding.APPLICATION_JSON


def answer_status(mon: Monitor, query: zenoh.Query) -> None:
    """``<prefix>/<id>/status`` (``*`` for every screen): one reply per screen seen and asked for."""
    try:
        if not mon.active:
            return  # a standby: the active daemon answers
        sid = screen_of_key(mon.opts.prefix, str(query.key_expr), "status")
        ids = [sid] if sid is not None else None if "*" in str(query.key_expr) else []
        for status in mon.status(ids):
            k = key(mon.opts.prefix, status["screen_id"], "status")
            if query.key_expr.intersects(k):  # a query narrower than --screens gets only its screens
                query.reply(k, json.dumps(status), encoding=JSON)
    except Exception:  # noqa: BLE001
        mon.counters.callback_errors += 1
        log.exception("status query failed")


def answer_commission(mon: Monitor, query: zenoh.Query) -> None:
    """``<prefix>/<id>/commission``: restart that screen's commissioning (an operator's act)."""
    try:
        sid = screen_of_key(mon.opts.prefix, str(query.key_expr), "commission")
        if sid is not None and share_of(sid, mon.opts.worker[1]) != mon.opts.worker[0]:
            return  # another worker process's screen: it answers
        if sid is None:
            if mon.active and mon.opts.worker[0] == 0:  # one error reply, whatever the workers
                query.reply_err(json.dumps({"error": f"{query.key_expr} names no single valid screen"}))
            return
        with mon._lock:
            archived = mon.store.archive(sid) if mon.store is not None else None
            seen = mon.pipeline.recommission(sid)
            mon.overload.commissioning(sid)  # never shed until it ends (a standby's too: it stays ready)
        body = {"screen_id": sid, "commissioning": "restarted" if seen else "starts with its first block",
                "needed_s": mon.cfg.pipeline.commissioning_s, "replaced_baseline": str(archived or "") or None,
                "saved": mon.store is not None}
        log.info("%s: commissioning restarted on request%s", sid, f"; old baseline kept as {archived}"
                 if archived else "")
        if mon.active:  # a standby restarts it too, silently: it must stay ready to take over
            query.reply(key(mon.opts.prefix, sid, "commission"), json.dumps(body), encoding=JSON)
    except Exception:  # noqa: BLE001
        mon.counters.callback_errors += 1
        log.exception("commission query failed")


def status_replies(mon: Monitor, screen_ids: Sequence[str] | None) -> list[dict[str, Any]]:
    """:meth:`Monitor.status <monitor.live.daemon.Monitor.status>`."""
    with mon._lock:
        shed = mon.overload.arrived
        asked = [*mon.pipeline.screen_ids, *(i for i in list(shed) if i not in mon.pipeline)] \
            if screen_ids is None else screen_ids
        k, n = mon.opts.worker
        daemon = {**counters_reply(mon.counters, mon.pipeline.rejected, mon.recorder), "screens": mon.screens,
                  "role": "active" if mon.active else "standby", "worker": f"{k + 1}/{n}",
                  "shedding": mon.overload.reply()}
        return [{**(mon.pipeline.status(i) if i in mon.pipeline else shed_status(i)),
                 **data_age(shed if i in shed else mon._last_arrival, i),
                 "shed": mon.overload.is_shed(i), "monitor": daemon} for i in asked if i in mon.pipeline or i in shed]


def summary_lines(mon: Monitor) -> list[str]:
    """One health summary line per screen, sorted by id (the daemon logs them every ``--summary-every`` s)."""
    with mon._lock:
        snaps = {sid: mon.pipeline.snapshot(sid) for sid in sorted(mon.pipeline.screen_ids)}
        return [format_summary(mon.pipeline.summary(sid), s.blocks, unknown_reason(s.latest)) for sid, s in snaps.items()]
