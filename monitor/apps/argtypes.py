"""Validated command-line argument types (file and folder checks: :mod:`.outputs`).

Each helper is an argparse ``type=``: a bad value becomes argparse's one-line usage error naming the option.

>>> number(lo=0, lo_open=True)("2.5")
2.5
>>> number(lo=0, lo_open=True)("nan")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: must be a finite number > 0, got 'nan'
"""

from __future__ import annotations

import argparse
import ipaddress
import math
import os
import re
from collections.abc import Callable
from typing import NoReturn

from ..constants import MONITOR_ID, OWN_ID_REFUSED, valid_screen_id
from ..errors import MonitorError

__all__ = ["Parser", "number", "integer", "path", "key_segment", "screen_id", "screens_expr", "record_raw_expr",
           "is_ip", "host_name", "http_address", "host_port", "opcua_url", "cores", "LOG_LEVELS", "MAX_MB"]

LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")
MAX_MB = float(1 << 20)  # the most a size option (MB) takes: 1 TB; more is a typo, and its bytes overflow int()


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line ``error: ... (see PROG --help)``, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _bounds(lo: float | None, hi: float | None, lo_open: bool) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:.10g}")
    if hi is not None:
        parts.append(f"<= {hi:.10g}")
    return " and ".join(parts)


def number(lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> Callable[[str], float]:
    """A finite float in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    want = "a finite number" + (" " + _bounds(lo, hi, lo_open) if lo is not None or hi is not None else "")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        ok = math.isfinite(v) and (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or v <= hi)
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return v

    parse.__name__ = "number"
    return parse


def integer(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """An integer in [lo, hi]."""
    want = "an integer" + (" " + _bounds(lo, hi, False) if lo is not None or hi is not None else "")

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return v

    parse.__name__ = "integer"
    return parse


def path(text: str) -> str:
    """A file or folder name, not empty (an empty one would silently mean none, or this folder).

    >>> path("")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be a file or folder name, got ''
    """
    if not text:
        raise argparse.ArgumentTypeError(f"must be a file or folder name, got {text!r}")
    return text


def key_segment(text: str) -> str:
    """A Zenoh key prefix: non-empty, no wildcard or special characters, no space (a pasted ``"screens "``
    is a key no sensor publishes on), no leading/trailing ``/``.

    >>> key_segment("site/screens")
    'site/screens'
    >>> key_segment("screens ")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be a key like 'screens' or 'site/screens' (non-empty, no * $ ? # or spaces, no leading, trailing or double /), got 'screens '
    """
    bad = [c for c in text if c in "*$?#" or c.isspace() or not c.isprintable()]
    if not text or bad or text.startswith("/") or text.endswith("/") or "//" in text:
        raise argparse.ArgumentTypeError(
            f"must be a key like 'screens' or 'site/screens' (non-empty, no * $ ? # or spaces, no leading, "
            f"trailing or double /), got {text!r}")
    return text


def screen_id(text: str) -> str:
    """A screen id as the contract allows it: 1-64 of A-Z a-z 0-9 _ -."""
    if not valid_screen_id(text):
        raise argparse.ArgumentTypeError(f"a screen id is 1-64 of A-Z a-z 0-9 _ -, got {text!r}")
    if text == MONITOR_ID:
        raise argparse.ArgumentTypeError(OWN_ID_REFUSED)
    return text


def screens_expr(text: str) -> str:
    """``--screens``: a Zenoh key expression for the screen id (``north-$*``, ``*``, ``**``), canonical.
    >>> screens_expr("a: b")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards *, $* or **
    """
    from ..live.subset import canonical_screens

    try:
        return canonical_screens(text)
    except MonitorError as exc:  # argparse names the option itself: drop canonical_screens's "--screens 'x': "
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--screens {text!r}: ")) from None


def record_raw_expr(text: str) -> str:
    """``--record-raw``: ``none`` (no screen), or a key expression for the screen id as ``--screens``.

    >>> record_raw_expr("none"), record_raw_expr("north-$*")
    ('none', 'north-$*')
    >>> record_raw_expr("a b")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards *, $* or **, or none; got 'a b'
    """
    from ..live.subset import NO_SCREENS

    if text == NO_SCREENS:
        return text
    try:
        return screens_expr(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{exc}, or {NO_SCREENS}; got {text!r}") from None


def is_ip(text: str) -> bool:
    """Whether ``text`` is an IPv4 or IPv6 address (unbracketed).

    >>> is_ip("::1"), is_ip("10.0.0.1"), is_ip("localhost")
    (True, True, False)
    """
    try:
        ipaddress.ip_address(text)
    except ValueError:
        return False
    return True


_DNS_LABEL = r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
_DNS_NAME = re.compile(rf"{_DNS_LABEL}(\.{_DNS_LABEL})*")


def host_name(text: str) -> str:
    """A host's IP address or DNS name (ASCII labels of letters, digits and -, as a certificate names it).

    >>> host_name("::1"), host_name("monitor.plant-1.example")
    ('::1', 'monitor.plant-1.example')
    >>> host_name("a b")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be an IP address or a DNS name (ASCII letters, digits, - and .), got 'a b'
    """
    if is_ip(text) or (len(text) <= 253 and _DNS_NAME.fullmatch(text)):
        return text
    raise argparse.ArgumentTypeError(f"must be an IP address or a DNS name (ASCII letters, digits, - and .), "
                                     f"got {text!r}")


def http_address(text: str) -> tuple[str, int]:
    """HOST:PORT to serve on: an IP address or ``localhost`` (IPv6 in brackets), port 1-65535.

    >>> http_address("127.0.0.1:8080"), http_address("[::1]:80"), http_address("localhost:9000")
    (('127.0.0.1', 8080), ('::1', 80), ('localhost', 9000))
    >>> http_address("8080")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be HOST:PORT, e.g. 127.0.0.1:8080 (an IP address or localhost, port 1-65535), got '8080'
    """
    got = _host_port(text, None, ip_only=True)
    if got is None:
        raise argparse.ArgumentTypeError(f"must be HOST:PORT, e.g. 127.0.0.1:8080 (an IP address or localhost, "
                                         f"port 1-65535), got {text!r}")
    return got


_HOST = re.compile(r"[A-Za-z0-9.-]+|\[[0-9A-Fa-f:.]+\]")  # a name, an IPv4 address or a bracketed IPv6 one


def _host_port(text: str, default_host: str | None, ip_only: bool = False) -> tuple[str, int] | None:
    """(host, port) of HOST:PORT, or None; ``ip_only``: the host an IP address or ``localhost``."""
    host, _, port = text.rpartition(":")
    host = host or default_host or ""
    if not (_HOST.fullmatch(host) and port.isascii() and port.isdigit() and 0 < int(port) < 65536):
        return None
    host = host.strip("[]")
    if ip_only and not (host == "localhost" or is_ip(host)):
        return None
    return host, int(port)


def host_port(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv6 in brackets) or a bare ``PORT`` on 127.0.0.1; port 1-65535.

    >>> host_port("127.0.0.1:8765"), host_port("8765"), host_port("[::1]:8765")
    (('127.0.0.1', 8765), ('127.0.0.1', 8765), ('::1', 8765))
    """
    got = _host_port(text, "127.0.0.1")
    if got is None:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT (e.g. 127.0.0.1:8765) with a port from 1 to 65535, "
                                         f"got {text!r}")
    return got


def opcua_url(text: str) -> str:
    """An ``opc.tcp://HOST:PORT`` URL (an optional path after the port is kept).

    >>> opcua_url("opc.tcp://127.0.0.1:4840")
    'opc.tcp://127.0.0.1:4840'
    """
    scheme, sep, rest = text.partition("://")
    if scheme != "opc.tcp" or not sep or _host_port(rest.split("/", 1)[0], None) is None:
        raise argparse.ArgumentTypeError(f"expected opc.tcp://HOST:PORT (e.g. opc.tcp://127.0.0.1:4840) with a port "
                                         f"from 1 to 65535, got {text!r}")
    return text


def cores() -> int:
    """The processors this process may run on (its affinity: a container or ``taskset`` may allow
    fewer than the machine has); what ``--jobs 0`` means."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # no affinity on this system
        return os.cpu_count() or 1
