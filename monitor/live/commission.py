"""The ``<prefix>/<id>/commission`` queryable of the monitor daemon."""

from __future__ import annotations

import json
import logging
from typing import TYPE_CHECKING

import zenoh

from ..io.contract import key, screen_of_key

if TYPE_CHECKING:
    from .daemon import Monitor

__all__ = ["answer_commission"]

log = logging.getLogger("monitor.daemon")
JSON = zenoh.Encoding.APPLICATION_JSON


def answer_commission(mon: Monitor, query: zenoh.Query) -> None:
    """``<prefix>/<id>/commission``: restart that screen's commissioning (an operator's act)."""
    try:
        sid = screen_of_key(mon.opts.prefix, str(query.key_expr), "commission")
        if sid is None:
            query.reply_err(json.dumps({"error": f"{query.key_expr} names no single valid screen"}))
            return
        with mon._lock:
            archived = mon.store.archive(sid) if mon.store is not None else None
            seen = mon.pipeline.recommission(sid)
        body = {"screen_id": sid, "commissioning": "restarted" if seen else "starts with its first block",
                "needed_s": mon.cfg.pipeline.commissioning_s, "replaced_baseline": str(archived or "") or None,
                "saved": mon.store is not None}
        log.info("%s: commissioning restarted on request%s", sid, f"; old baseline kept as {archived}"
                 if archived else "")
        query.reply(key(mon.opts.prefix, sid, "commission"), json.dumps(body), encoding=JSON)
    except Exception:  # noqa: BLE001
        mon.counters.callback_errors += 1
        log.exception("commission query failed")
