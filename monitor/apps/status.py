"""``python -m monitor status [SCREEN]`` and ``python -m monitor watch [SCREEN]``: the fleet in a terminal.

Both ask the running monitor's queryable ``<prefix>/*/status`` (or
``<prefix>/SCREEN/status``) over Zenoh and print the table of
:mod:`monitor.apps.status_table`, worst screen first. ``status`` prints it once
(``--json``: the raw replies, one JSON object a line) and exits 1 when no
monitor answers within ``--timeout``; ``watch`` asks again every ``--every``
seconds, redrawing the screen on a terminal (ANSI clear) and printing one table
per interval otherwise, until Ctrl-C or ``--duration``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import TYPE_CHECKING, Any

from ..io.contract import DEFAULT_PREFIX, key
from .argtypes import key_segment, number, screen_id
from .cli_common import add_zenoh_options, open_session
from .status_table import format_table

if TYPE_CHECKING:
    import zenoh

__all__ = ["add_status", "ask_status", "CLEAR"]

CLEAR = "\x1b[H\x1b[2J"  # cursor home, erase the screen


def _key(args: argparse.Namespace) -> str:
    return key(args.prefix, args.screen, "status") if args.screen else f"{args.prefix}/*/status"


def ask_status(session: zenoh.Session, key_expr: str, timeout: float) -> tuple[list[str], list[str]]:
    """The status replies (JSON text, as sent) and the error replies of one query: every reply, not one per
    key (Zenoh's default), so that a screen two daemons serve shows twice (the table says so)."""
    import zenoh

    ok, errors = [], []
    for r in session.get(key_expr, timeout=timeout, consolidation=zenoh.ConsolidationMode.NONE):
        if r.ok is not None:
            ok.append(r.ok.payload.to_string())
        elif r.err is not None:
            errors.append(r.err.payload.to_string())
    return ok, errors


def _nobody(args: argparse.Namespace, errors: list[str]) -> str:
    why = f" (errors: {'; '.join(errors)})" if errors else ""
    seen = f"screen {args.screen}" if args.screen else "a screen"
    return f"no status on {_key(args)} within {args.timeout:g} s{why}: is the monitor running, and has it seen {seen}?"


def _table(replies: list[str]) -> str:
    statuses: list[dict[str, Any]] = [json.loads(r) for r in replies]
    return format_table(statuses)


def cmd_status(args: argparse.Namespace) -> int:
    with open_session(args) as session:
        replies, errors = ask_status(session, _key(args), args.timeout)
    if not replies:
        print(f"error: {_nobody(args, errors)}", file=sys.stderr)
        return 1
    print("\n".join(replies) if args.json else _table(replies))
    return 0


def cmd_watch(args: argparse.Namespace) -> int:
    """Redraw until Ctrl-C (exit 0, nothing else printed) or ``--duration``."""
    tty = sys.stdout.isatty()
    end = time.monotonic() + (args.duration if args.duration is not None else float("inf"))
    try:
        with open_session(args) as session:
            while True:
                asked = time.monotonic()
                replies, errors = ask_status(session, _key(args), args.timeout)
                head = (f"{_key(args)} at {time.strftime('%H:%M:%S')}, every {args.every:g} s"
                        + (" (Ctrl-C ends)" if tty else ""))
                body = _table(replies) if replies else _nobody(args, errors) + " Asking again."
                print((CLEAR if tty else "") + head + "\n" + body + ("" if tty else "\n"), flush=True)
                next_at = asked + args.every
                if next_at > end:
                    return 0
                time.sleep(max(next_at - time.monotonic(), 0.0))
    except KeyboardInterrupt:
        return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("screen", nargs="?", type=screen_id, help="only this screen (default: every screen)")
    p.add_argument("--prefix", default=DEFAULT_PREFIX, type=key_segment, help="key prefix (default screens)")
    p.add_argument("--timeout", type=number(lo=0, lo_open=True, hi=3600), default=5.0,
                   help="s to wait for the monitor's answer (default 5)")
    add_zenoh_options(p)


def add_status(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("status", help="the fleet as a table, worst screen first, from the running monitor")
    _common(p)
    p.add_argument("--json", action="store_true", help="the raw status replies, one JSON object a line")
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("watch", help="the status table, redrawn every few seconds until Ctrl-C")
    _common(p)
    p.add_argument("--every", type=number(lo=0.2, hi=3600), default=2.0, help="s between redraws (default 2)")
    p.add_argument("--duration", type=number(lo=0, lo_open=True), help="stop after this many seconds "
                                                                     "(default: until Ctrl-C)")
    p.set_defaults(func=cmd_watch)
