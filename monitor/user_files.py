"""Files a user names (settings, layouts, recordings, keys): checked to be regular files, then read.

A FIFO or device would make a read wait for a writer or never end, a folder is no
file, and a missing one is named with the option it was given to; each is one
:class:`~monitor.errors.MonitorError` (or the subclass the caller names).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import MonitorError

__all__ = ["check_regular_file", "read_user_bytes", "read_user_text"]


def check_regular_file(path: str | Path, what: str, error: type[MonitorError] = MonitorError) -> Path:
    """``path`` if it is a regular file (or a link to one); else ``error`` starting with ``what``: missing,
    a folder, or a FIFO or device (reading those would wait for a writer, or never end).

    >>> check_regular_file("/", "--config /")
    Traceback (most recent call last):
    ...
    monitor.errors.MonitorError: --config /: is a directory, not a file
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise error(f"{what}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise error(f"{what}: is a directory, not a file")
    if not stat.S_ISREG(mode):
        raise error(f"{what}: not a regular file (a pipe or a device)")
    return Path(path)


def read_user_bytes(path: str | Path, what: str, error: type[MonitorError] = MonitorError) -> bytes:
    """The bytes of a file the user named (checked by :func:`check_regular_file`); ``error`` naming ``what``."""
    try:
        return check_regular_file(path, what, error).read_bytes()
    except OSError as exc:
        raise error(f"{what}: cannot read it ({exc.strerror or exc})") from None


def read_user_text(path: str | Path, what: str, error: type[MonitorError] = MonitorError) -> str:
    """The UTF-8 text of a file the user named, as :func:`read_user_bytes`; not UTF-8 is ``error`` too.

    >>> read_user_text("/nonexistent.toml", "--fleet /nonexistent.toml")
    Traceback (most recent call last):
    ...
    monitor.errors.MonitorError: --fleet /nonexistent.toml: No such file or directory
    """
    try:
        return read_user_bytes(path, what, error).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what}: not UTF-8 text (byte {exc.start})") from None
