"""``monitor run``'s views of the fleet: ``--http``, ``--foxglove HOST:PORT`` and ``--opcua URL`` (all off by default).

The servers are started before the monitor (so a port in use is one line, exit 2, before
anything else runs) and handed to :func:`monitor.live.serve.serve`, which closes them
when the daemon stops; whatever stops the command closes them too.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import ExitStack, closing, contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import MonitorError
from .argtypes import host_port, opcua_url, path
from .dashboard_cli import open_dashboard

if TYPE_CHECKING:  # the live layer (Zenoh, the servers) is imported only when a view is asked for
    from ..live.sinks import Sink
    from ..pipeline.config import MonitorConfig

__all__ = ["add_view_options", "open_views"]


def add_view_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("views of the fleet (see README, Foxglove and OPC UA)")
    g.add_argument("--foxglove", type=host_port, metavar="HOST:PORT",
                   help="serve a live Foxglove WebSocket, e.g. 127.0.0.1:8765 (default off)")
    g.add_argument("--opcua", type=opcua_url, metavar="URL",
                   help="serve OPC UA for the control room, e.g. opc.tcp://127.0.0.1:4840 (default off)")
    g.add_argument("--opcua-cert", type=path, metavar="FILE",
                   help="the OPC UA server's certificate (PEM or DER): then only Basic256Sha256 SignAndEncrypt is offered")
    g.add_argument("--opcua-key", type=path, metavar="FILE", help="its private key (PEM or DER)")


@contextmanager
def open_views(args: argparse.Namespace, config: MonitorConfig,
               forget_after_s: float) -> Iterator[list[Sink]]:
    """Start the servers asked for; yield them for ``serve(views=...)``; close them after (a second
    close does nothing: the daemon's stop has usually closed them already).

    ``forget_after_s``: the dashboard drops a screen silent this long (the daemon's ``--evict-after``).
    """
    cert, key = args.opcua_cert, args.opcua_key
    if bool(cert) != bool(key) or (cert and not args.opcua):
        raise MonitorError("--opcua-cert and --opcua-key go together, with --opcua")
    with ExitStack() as stack:
        views: list[Sink] = []
        if args.http:
            views.append(stack.enter_context(closing(open_dashboard(args.http, config, True, forget_after_s))))
        if args.foxglove:
            from ..live.foxglove_view import FoxgloveView

            host, port = args.foxglove
            views.append(stack.enter_context(closing(FoxgloveView(host, port, args.prefix))))
        if args.opcua:
            from ..live.opcua_view import OpcUaView

            views.append(stack.enter_context(closing(OpcUaView(args.opcua, _path(cert), _path(key)))))
        yield views


def _path(value: str | None) -> Path | None:
    return Path(value) if value else None
