"""``monitor run``'s daemon options from its arguments, and ``--workers N``: its worker processes.

:func:`daemon_options` is the one place the command's flags become
:class:`~monitor.live.options.DaemonOptions`, for a lone daemon and for each worker alike;
:func:`add_raw_options` adds the raw-recording flags (``--record-raw``, ``--ring-s``, ``--ring-mb``).
:func:`worker_main` is what each worker process of :func:`monitor.live.workers.serve_workers` runs.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError, MonitorError
from .argtypes import MAX_MB, number, record_raw_expr

if TYPE_CHECKING:
    from ..live.options import DaemonOptions

__all__ = ["daemon_options", "add_intake_options", "add_raw_options", "check_workers", "worker_main"]

SECURITY_FLAGS = {"tls_cert": "--tls-cert", "users_file": "--users-file", "acl": "--acl", "user": "--user"}
FILE_SECURITY = (("transport", "auth"), ("access_control",))  # what those flags set, in a --zenoh-config file


def daemon_options(args: argparse.Namespace) -> DaemonOptions:
    """The daemon's options from ``monitor run``'s parsed arguments (each already checked by its
    :mod:`.argtypes` type, so a bad one is the command's one line, with ``--workers N`` too)."""
    from ..live.options import DaemonOptions
    from ..live.shedding import ShedSettings

    return DaemonOptions(prefix=args.prefix, record_dir=None if args.no_record else Path(args.record_dir),
                         rotate_bytes=int(args.rotate_mb * (1 << 20)), rotate_s=args.rotate_min * 60,
                         state_dir=Path(args.state_dir) if args.state_dir else None,
                         summary_every_s=args.summary_every, evict_after_s=args.evict_after,
                         max_queue_bytes=args.max_queue_mb * (1 << 20), screens=args.screens,
                         failover=args.failover, record_raw=args.record_raw, ring_s=args.ring_s,
                         ring_bytes=int(args.ring_mb * (1 << 20)), shed=None if args.no_shed else ShedSettings(turn_s=args.shed_turn_s),
                         never_shed=args.never_shed)


def add_intake_options(p: argparse.ArgumentParser) -> None:
    """How much ``monitor run`` queues, and what it does when it cannot keep up (README: The monitor daemon)."""
    p.add_argument("--max-queue-mb", type=number(lo=0, lo_open=True, hi=MAX_MB), default=256.0,
                   help="payload MB queued at most (default 256)")
    p.add_argument("--no-shed", action="store_true",
                   help="under sustained overload, drop blocks of every screen alike rather than turn a stable "
                        "subset of screens away (the default: the rest are analysed whole)")
    p.add_argument("--shed-turn-s", type=number(lo=0, hi=86400), default=60.0, metavar="SECONDS",
                   help="under overload the shed screens take turns: each is analysed SECONDS at a time, once in every SECONDS / kept share "
                        "(default 60; 0: a fixed subset, the same screens shed all the overload long)")
    p.add_argument("--never-shed", default="none", type=record_raw_expr, metavar="KEYEXPR",
                   help="screens never turned away under overload (as --screens; default none): those the plant "
                        "cannot be without; the others are shed first")


def add_raw_options(p: argparse.ArgumentParser) -> None:
    """Which raw blocks ``monitor run`` records (README: The monitor daemon, Recording)."""
    p.add_argument("--record-raw", default="*", type=record_raw_expr, metavar="KEYEXPR",
                   help="record every raw block only of these screens (as --screens; none: no screen); the others' "
                        "only from --ring-s before to --ring-s after each alert (default *: every screen)")
    p.add_argument("--ring-s", type=number(lo=0), default=60.0,
                   help="s of sample time held per screen outside --record-raw, and recorded after an alert (default 60)")
    p.add_argument("--ring-mb", type=number(lo=0, lo_open=True, hi=MAX_MB), default=1024.0,
                   help="MB the ring holds at most over all screens (32 per screen; default 1024; per worker process)")


def check_workers(args: argparse.Namespace) -> None:
    """What ``--workers N`` (N > 1) cannot be combined with yet: one line naming it."""
    given = [flag for name, flag in SECURITY_FLAGS.items() if getattr(args, name, None)]
    if getattr(args, "zenoh_config", None):  # the same settings in a Zenoh file: the workers would be refused
        from ..live.transport import file_sets

        given += [f"--zenoh-config's {'/'.join(keys)}" for keys in FILE_SECURITY
                  if file_sets(Path(args.zenoh_config), *keys)]
    if given:
        raise ConfigError(f"--workers {args.workers} with {', '.join(given)}: not supported (the workers reach "
                          "their router over a local socket the ACL, TLS and password settings do not fit); use "
                          "--workers 1, or several daemons behind `monitor router`")


def _orphaned(parent: int, stop: threading.Event) -> None:
    """Stop this worker should the parent die without stopping it (kill -9): it is adopted by another."""
    while not stop.wait(0.5):
        if os.getppid() != parent:
            stop.set()


def worker_main(k: int, n: int, endpoint: str, ready: Any, args: argparse.Namespace) -> None:
    """Worker k of n: a daemon on a client session of the parent's router at ``endpoint`` until SIGTERM."""
    from ..live.serve import serve
    from ..live.transport import FAILOVER_LEASE_S, set_lease, zenoh_config
    from ..live.workers import remove_socket_folder
    from ..pipeline.config import MonitorConfig
    from .cli_common import setup_logging

    stop = threading.Event()  # (SIGINT stays blocked from birth: Ctrl-C is the parent's, which stops the workers)
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    parent = os.getppid()
    threading.Thread(target=_orphaned, args=(parent, stop), name="monitor-parent-watch", daemon=True).start()
    setup_logging(args.log_level, tag=f"w{k + 1}/{n}")
    conf = zenoh_config(connect=[endpoint], mode="client")
    if args.failover:
        set_lease(conf, FAILOVER_LEASE_S)
    try:
        mon = serve(conf, MonitorConfig.load(args.config), replace(daemon_options(args), worker=(k, n)), stop,
                    ready=ready.set)
    except MonitorError as exc:  # one line, as a lone daemon's; the parent logs the exit and starts it again
        logging.getLogger("monitor.workers").error("%s", exc)
        raise SystemExit(1) from None
    for line in mon.summary_lines():
        print(line, flush=True)
    if os.getppid() != parent:  # the parent died without stopping us: its socket's folder is left to us
        remove_socket_folder(endpoint)
