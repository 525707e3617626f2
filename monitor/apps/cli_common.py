"""Command-line pieces shared by ``monitor`` and ``replay``: Zenoh options, logging, error handling.

Every command's ``main`` goes through :func:`run_main`: a
:class:`~monitor.errors.MonitorError` or ``OSError`` becomes one line
``error: ...`` and exit code 2, Ctrl-C one line ``interrupted`` and 130.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import MonitorError

if TYPE_CHECKING:
    import zenoh

__all__ = ["add_zenoh_options", "session_from_args", "setup_logging", "run_main", "progress_printer", "EXIT_USAGE",
           "EXIT_INTERRUPTED"]

EXIT_USAGE = 2  # bad input, settings or files
EXIT_INTERRUPTED = 130  # Ctrl-C


def add_zenoh_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to (repeatable). With neither: the monitor listens "
                        "on tcp/127.0.0.1:7447, simulators and replay connect there")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config (routers, TLS, auth)")
    p.add_argument("--mode", choices=("peer", "client", "router"), help="Zenoh session mode (default peer)")


def session_from_args(args: argparse.Namespace, serve: bool = False) -> zenoh.Config:
    """The Zenoh config of a command; with no endpoint and no file, the monitor (``serve``)
    listens on tcp/127.0.0.1:7447 and the other commands connect there."""
    from ..live.transport import DEFAULT_ENDPOINT, zenoh_config

    listen, connect = args.listen, args.connect
    if not (listen or connect or args.zenoh_config):
        listen, connect = ([DEFAULT_ENDPOINT], None) if serve else (None, [DEFAULT_ENDPOINT])
    return zenoh_config(listen, connect, args.zenoh_config, args.mode)


def setup_logging(level: str = "INFO") -> None:
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s", datefmt="%H:%M:%S")


def run_main(command: Callable[[], int]) -> int:
    """Run a command; its errors become one line on standard error and an exit code."""
    try:
        return command()
    except (MonitorError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def progress_printer(label: str) -> Callable[[int, int], None]:
    """A one-line progress bar with an estimate of the time left, on standard error."""
    started = time.monotonic()

    def show(done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        spent = time.monotonic() - started
        eta = f", {spent * (1 - frac) / frac:4.0f} s left" if 0 < frac < 1 else ""
        end = "\n" if frac >= 1 else ""
        print(f"\r{label} [{bar:<30}] {100 * frac:5.1f} %{eta}   ", end=end, file=sys.stderr, flush=True)

    return show
