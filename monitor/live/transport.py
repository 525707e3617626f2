"""Zenoh session configuration (the only module that knows Zenoh's config keys)."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import zenoh

__all__ = ["zenoh_config", "free_port", "loopback", "DEFAULT_ENDPOINT"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def zenoh_config(listen: list[str] | None = None, connect: list[str] | None = None,
                 config_file: str | Path | None = None, mode: str | None = None) -> zenoh.Config:
    """A session config: a Zenoh JSON5 file if given, then explicit endpoints and mode on top.

    Without a file, multicast scouting is off, so a session only meets the peers it is told
    of, and it listens only where told (Zenoh's own default would listen on every interface).
    """
    if config_file:
        conf = zenoh.Config.from_file(str(config_file))
    else:
        conf = zenoh.Config()
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", json.dumps(list(listen or [])))
    if mode:
        conf.insert_json5("mode", json.dumps(mode))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return conf


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def loopback(port: int) -> str:
    """The TCP endpoint on 127.0.0.1 at ``port``."""
    return f"tcp/127.0.0.1:{port}"
