"""Command-line pieces shared by ``monitor`` and ``replay``: Zenoh session options, logging."""

from __future__ import annotations

import argparse
import logging


def add_zenoh_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--zenoh-config", metavar="FILE", help="Zenoh JSON5 config (routers, TLS, auth)")
    p.add_argument("--mode", choices=("peer", "client", "router"), help="Zenoh session mode (default peer)")


def session_from_args(args):
    from .transport import zenoh_config

    return zenoh_config(args.listen, args.connect, args.zenoh_config, args.mode)


def setup_logging(level: str = "INFO") -> None:
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s", datefmt="%H:%M:%S")
