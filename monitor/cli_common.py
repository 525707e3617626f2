"""Command-line pieces shared by ``monitor`` and ``replay``: Zenoh session options, logging."""

from __future__ import annotations

import argparse
import logging


def add_zenoh_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to (repeatable). With neither: the monitor listens "
                        "on tcp/127.0.0.1:7447, simulators and replay connect there")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config (routers, TLS, auth)")
    p.add_argument("--mode", choices=("peer", "client", "router"), help="Zenoh session mode (default peer)")


def session_from_args(args, serve: bool = False):
    """The Zenoh config of a command; with no endpoint and no file, the monitor (``serve``)
    listens on tcp/127.0.0.1:7447 and the other commands connect there."""
    from .transport import DEFAULT_ENDPOINT, zenoh_config

    listen, connect = args.listen, args.connect
    if not (listen or connect or args.zenoh_config):
        listen, connect = ([DEFAULT_ENDPOINT], None) if serve else (None, [DEFAULT_ENDPOINT])
    return zenoh_config(listen, connect, args.zenoh_config, args.mode)


def setup_logging(level: str = "INFO") -> None:
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s", datefmt="%H:%M:%S")
