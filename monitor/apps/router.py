"""``python -m monitor router``: a Zenoh router for a fleet served by several daemons.

The router is Zenoh's own (a session in ``mode: "router"``, the routing of ``zenohd`` inside the
Python package), not a broker of this project: sensors, daemons (``monitor run --mode client
--connect ROUTER --screens KEYEXPR``) and operators' tools connect to it, and it routes each key
only to the sessions that declared an interest in it. It runs until SIGINT or SIGTERM (exit 0).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

from .argtypes import number, path
from .cli_common import add_zenoh_options, session_from_args

__all__ = ["add_router", "cmd_router"]


def cmd_router(args: argparse.Namespace) -> int:
    from ..live.transport import endpoints, open_session

    args.mode = "router"
    conf = session_from_args(args, serve=True)  # no endpoint given: listens on tcp/127.0.0.1:7447
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with open_session(conf) as session:
        print(f"Zenoh router {session.info.zid()} listening on {endpoints(conf, 'listen/endpoints')}, connecting to "
              f"{endpoints(conf, 'connect/endpoints')} (retried until they answer; Ctrl-C or SIGTERM ends)",
              file=sys.stderr, flush=True)
        stop.wait(args.duration)
    print("router stopped", file=sys.stderr)
    return 0


def add_router(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("router", help="a Zenoh router: several daemons (--screens) serve one fleet behind it")
    add_zenoh_options(p, mode=False)
    p.add_argument("--users-file", type=path, metavar="FILE",
                   help="accepted users, one user:password a line; others are refused")
    p.add_argument("--duration", type=number(lo=0, lo_open=True),
                   help="stop after this many seconds (default: run until signalled)")
    p.set_defaults(func=cmd_router)
