"""The ``--http HOST:PORT`` option of ``monitor run`` and ``replay``: the web dashboard, off by default.

Without the option nothing listens. With it the dashboard binds where told
(a bare ``--http`` is 127.0.0.1:8080, loopback only); an address other than a
loopback one is served only because it was given, with one warning line: the
pages are read-only but have no login.
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
from typing import TYPE_CHECKING

from .argtypes import http_address

if TYPE_CHECKING:
    from ..live.dashboard import DashboardServer
    from ..pipeline.config import MonitorConfig

__all__ = ["add_http_option", "open_dashboard", "DEFAULT_HTTP"]

DEFAULT_HTTP = ("127.0.0.1", 8080)


def add_http_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--http", type=http_address, nargs="?", const=DEFAULT_HTTP, metavar="HOST:PORT",
                   help="serve the web dashboard here (bare flag: 127.0.0.1:8080; default: off)")


def _loopback(host: str) -> bool:
    return host == "localhost" or ipaddress.ip_address(host).is_loopback


def open_dashboard(address: tuple[str, int], config: MonitorConfig, live: bool,
                   forget_after_s: float = 3600.0) -> DashboardServer:
    """Start the dashboard now (a port in use: one line, exit 2) and say where it is, on standard error."""
    from ..live.dashboard import start_dashboard

    server = start_dashboard(address, config, live, forget_after_s=forget_after_s)
    print(f"dashboard: {server.url}", file=sys.stderr, flush=True)
    if not _loopback(address[0]):
        print(f"warning: the dashboard on {address[0]} is reachable from other machines and has no login",
              file=sys.stderr, flush=True)
    return server
