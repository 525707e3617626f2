"""Zenoh session configuration and opening (the only modules that know Zenoh's config keys are
this one and :mod:`monitor.live.security`).

Whatever Zenoh refuses (a malformed endpoint, a port in use, no router, a bad config file)
becomes a :class:`~monitor.live.security.SessionError`: one line naming the option.
"""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path
from typing import Any

import json5
import zenoh

from ..user_files import read_user_text
from .security import Security, SessionError, apply_security

__all__ = ["probe_router", "zenoh_config", "set_lease", "endpoints", "endpoint_list", "FAILOVER_LEASE_S", "open_session", "file_sets",
           "free_port", "loopback", "DEFAULT_ENDPOINT", "SOCKET_FOLDER_PREFIX", "Security", "SessionError"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
SOCKET_FOLDER_PREFIX = "monitor-workers-"  # the private folder of a --workers router's socket, in the temp dir
_ENDPOINT = re.compile(r"^([a-z0-9-]+)/([^?#]+)([?#].*)?$")
_PORTED = {"tcp", "tls", "udp", "quic", "ws"}
FAILOVER_LEASE_S = 2.0  # a failover daemon's lease: a standby hears of a lost active within this
_SOURCE = re.compile(r"\s+at /\S+\.rs:\d+\.?")  # Zenoh's Rust source locations


def _clean(exc: BaseException) -> str:
    """Zenoh's message on one line, without its source locations."""
    return " ".join(_SOURCE.sub("", str(exc)).split()).rstrip(".") or type(exc).__name__


def _check_endpoints(endpoints: list[str], option: str, tls: bool) -> None:
    for ep in endpoints:
        m = _ENDPOINT.match(ep)
        if not m:
            raise SessionError(f"{option} {ep!r}: not an endpoint of the form <protocol>/<address>, "
                               "e.g. tcp/127.0.0.1:7447")
        proto, addr = m.group(1), m.group(2)
        if proto in _PORTED:
            port = addr.rpartition(":")[2]
            if not (port.isascii() and port.isdigit() and int(port) <= 65535 and ":" in addr):
                raise SessionError(f"{option} {ep}: expected host:port with a port from 0 to 65535")
            if option == "--connect" and int(port) == 0:
                raise SessionError(f"{option} {ep}: port 0 is for --listen (any free port); connect to 1 to 65535")
        if tls and proto != "tls":
            raise SessionError(f"{option} {ep}: with --tls-cert every endpoint must be tls/..., "
                               f"e.g. tls/{addr}")


def _load_file(path: Path) -> tuple[zenoh.Config, dict[str, Any]]:
    """A Zenoh JSON5 file, and what it sets (to apply defaults only where it sets nothing)."""
    text = read_user_text(path, f"--zenoh-config {path}", SessionError)
    try:
        tree = json5.loads(text)
    except ValueError as exc:
        raise SessionError(f"--zenoh-config {path}: not JSON5: {str(exc).replace('<string>:', 'line ')}") from None
    if not isinstance(tree, dict):
        raise SessionError(f"--zenoh-config {path}: expected a JSON5 object {{...}}")
    try:
        return zenoh.Config.from_json5(text), tree
    except zenoh.ZError as exc:
        raise SessionError(f"--zenoh-config {path}: {_clean(exc)}") from None


def file_sets(path: Path, *keys: str) -> bool:
    """Whether the Zenoh config file at ``path`` sets the key ``keys`` (e.g. "listen", "endpoints")."""
    return _sets(_load_file(path)[1], *keys)


def _sets(tree: dict[str, Any], *path: str) -> bool:
    node: Any = tree
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def zenoh_config(listen: list[str] | None = None, connect: list[str] | None = None,
                 config_file: str | Path | None = None, mode: str | None = None,
                 security: Security | None = None) -> zenoh.Config:
    """A session config: a Zenoh JSON5 file if given, then explicit endpoints, mode and security.

    Multicast scouting is off, so a session only meets the peers it is told of, and it listens
    only where told (Zenoh's own default would listen on every interface); a config file that
    sets either of these keeps its own.
    """
    sec = security or Security()
    _check_endpoints(list(listen or []), "--listen", sec.tls)
    _check_endpoints(list(connect or []), "--connect", sec.tls)
    conf, tree = _load_file(Path(config_file)) if config_file else (zenoh.Config(), {})
    try:
        if not _sets(tree, "scouting", "multicast", "enabled"):
            conf.insert_json5("scouting/multicast/enabled", "false")
        if listen or not _sets(tree, "listen", "endpoints"):
            conf.insert_json5("listen/endpoints", json.dumps(list(listen or [])))
        if connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
        if mode:
            conf.insert_json5("mode", json.dumps(mode))
        apply_security(conf, sec)
    except zenoh.ZError as exc:
        raise SessionError(f"Zenoh config: {_clean(exc)}") from None
    return conf


def set_lease(conf: zenoh.Config, seconds: float) -> None:
    """Announce a link lease of ``seconds``: a node silent that long (a lost host or link) is dropped
    by the others, its liveliness tokens with it (Zenoh's default is 10 s; keep-alives go 4 times a lease)."""
    conf.insert_json5("transport/link/tx/lease", json.dumps(int(seconds * 1000)))


def endpoint_list(conf: zenoh.Config, key: str) -> list[str] | None:
    """The endpoints ``conf`` sets at ``key`` (e.g. "listen/endpoints"; those of every mode), None if unreadable."""
    try:
        eps = json.loads(conf.get_json(key))
    except (zenoh.ZError, ValueError):
        return None
    return [e for v in eps.values() for e in (v or [])] if isinstance(eps, dict) else list(eps)


def endpoints(conf: zenoh.Config, key: str) -> str:
    """The endpoints ``conf`` sets at ``key`` but a ``--workers`` router's own socket, comma-separated,
    "none" or "?" (unreadable)."""
    eps = endpoint_list(conf, key)
    return "?" if eps is None else ", ".join(e for e in eps if f"/{SOCKET_FOLDER_PREFIX}" not in e) or "none"


def open_session(conf: zenoh.Config) -> zenoh.Session:
    """``zenoh.open(conf)``; what Zenoh refuses becomes a one-line :class:`SessionError`."""
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        msg = _clean(exc)
        listen, connect = endpoints(conf, "listen/endpoints"), endpoints(conf, "connect/endpoints")
        if "Address already in use" in msg:
            raise SessionError(f"--listen {listen}: address already in use (another monitor running there?)") from None
        if "Unable to connect" in msg:
            raise SessionError(f"--connect {connect}: no Zenoh router answered (--mode client needs one running; "
                               "with TLS or a password, check they match)") from None
        if "TLS" in msg:
            raise SessionError(f"TLS (--tls-cert, --tls-key, --tls-ca): {msg}") from None
        raise SessionError(f"cannot open the Zenoh session (--listen {listen}, --connect {connect}): {msg}") from None


def probe_router(conf: zenoh.Config) -> None:
    """Open and close a session of ``conf`` (``--mode client``): a :class:`SessionError`, one line, when no
    router answers at its ``--connect``."""
    open_session(conf).close()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def loopback(port: int, protocol: str = "tcp") -> str:
    """The endpoint on 127.0.0.1 at ``port`` (``protocol`` tcp or tls)."""
    return f"{protocol}/127.0.0.1:{port}"
