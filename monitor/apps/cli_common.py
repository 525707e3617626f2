"""Command-line pieces shared by ``monitor`` and ``replay``: Zenoh options, logging, error handling.

Every command's ``main`` goes through :func:`run_main`: a
:class:`~monitor.errors.MonitorError` or ``OSError`` becomes one line
``error: ...`` and exit code 2, Ctrl-C one line ``interrupted`` and 130.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import MonitorError
from ..launch import EXIT_INTERRUPTED
from .argtypes import path as path_type

if TYPE_CHECKING:
    import zenoh

    from ..live.security import Security

__all__ = ["add_zenoh_options", "session_from_args", "security_from_args", "open_session", "setup_logging",
           "run_main", "EXIT_USAGE"]

EXIT_USAGE = 2  # bad input, settings or files


def add_zenoh_options(p: argparse.ArgumentParser, serve: bool = False, mode: bool = True) -> None:
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="Zenoh endpoint to connect to (repeatable). With neither: the monitor listens "
                        "on tcp/127.0.0.1:7447, simulators and replay connect there (tls/ with --tls-cert)")
    p.add_argument("--zenoh-config", type=path_type, metavar="FILE", help="Zenoh JSON5 config (routers, TLS, auth)")
    if mode:
        p.add_argument("--mode", choices=("peer", "client", "router"),
                       help="Zenoh session mode (default peer; router with --acl)")
    g = p.add_argument_group("security (see README, Security)")
    g.add_argument("--tls-cert", type=path_type, metavar="FILE",
                   help="this node's TLS certificate (PEM), for mutual TLS")
    g.add_argument("--tls-key", type=path_type, metavar="FILE", help="this node's TLS private key (PEM)")
    g.add_argument("--tls-ca", type=path_type, metavar="FILE",
                   help="the CA certificate (PEM) that signed the other nodes'")
    g.add_argument("--user", help="Zenoh user name to authenticate with (monitor or sensor under --acl)")
    g.add_argument("--password-file", type=path_type, metavar="FILE", help="file whose first line is --user's password")
    if serve:
        g.add_argument("--users-file", type=path_type, metavar="FILE",
                       help="accepted users, one user:password a line; others are refused")
        g.add_argument("--acl", action="store_true",
                       help="access control: only this monitor publishes features/alerts and answers "
                            "status/commission; user sensor may only publish centroid/accel")


def _path(value: str | None) -> Path | None:
    return Path(value) if value else None


def security_from_args(args: argparse.Namespace) -> Security:
    """The credentials given on the command line."""
    from ..live.security import Security

    def get(name: str) -> Path | None:
        return _path(getattr(args, name, None))

    return Security(tls_cert=get("tls_cert"), tls_key=get("tls_key"), tls_ca=get("tls_ca"),
                    user=getattr(args, "user", None), password_file=get("password_file"), users_file=get("users_file"),
                    acl_prefix=getattr(args, "prefix", "screens") if getattr(args, "acl", False) else None)


def session_from_args(args: argparse.Namespace, serve: bool = False) -> zenoh.Config:
    """The Zenoh config of a command; with no endpoint (given or in the file), the monitor
    (``serve``) listens on 127.0.0.1:7447 and the other commands connect there."""
    from ..live.transport import DEFAULT_ENDPOINT, zenoh_config

    sec = security_from_args(args)
    listen, connect = args.listen, args.connect
    default = DEFAULT_ENDPOINT.replace("tcp/", "tls/") if sec.tls else DEFAULT_ENDPOINT
    tree = _file_endpoints(args.zenoh_config)
    if serve and not (listen or connect) and not {"listen", "connect"} & tree:  # a daemon given a router: no port
        listen = [default]
    elif not serve and not (listen or connect) and not tree:
        connect = [default]
    mode = getattr(args, "mode", None) or ("router" if sec.acl_prefix is not None else None)
    return zenoh_config(listen, connect, args.zenoh_config, mode, sec)


def _file_endpoints(config_file: str | None) -> set[str]:
    """Which of listen and connect endpoints and multicast scouting a Zenoh config file sets."""
    if not config_file:
        return set()
    from ..live.transport import file_sets

    keys = {"listen": ("listen", "endpoints"), "connect": ("connect", "endpoints"),
            "scouting": ("scouting", "multicast", "enabled")}
    return {k for k, path in keys.items() if file_sets(Path(config_file), *path)}


def open_session(args: argparse.Namespace, serve: bool = False) -> zenoh.Session:
    """The command's Zenoh session; a refusal is one line naming the option (exit 2)."""
    from ..live.transport import open_session as open_conf

    return open_conf(session_from_args(args, serve))


def setup_logging(level: str = "INFO", tag: str = "") -> None:
    """Log lines on standard error; ``tag`` (e.g. ``w1/2``, a worker of ``--workers``) after the logger's name."""
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format=f"%(asctime)s %(levelname)-7s %(name)s{f'[{tag}]' if tag else ''}: %(message)s",
                        datefmt="%H:%M:%S")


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
