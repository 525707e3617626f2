"""The project's one exception family: every error a user can cause is a :class:`MonitorError`.

Each is also a ``ValueError`` (bad input). The command-line tools turn any of them
into one line ``error: ...`` and exit code 2.

>>> issubclass(ModelError, MonitorError) and issubclass(ModelError, ValueError)
True
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["MonitorError", "InvalidBlock", "ModelError", "ParamsError", "ScenarioError", "ConfigError",
           "RecordingError", "check_regular_file", "read_user_bytes", "read_user_text"]


class MonitorError(ValueError):
    """Base of every error the monitor raises for bad input, files or settings."""


class InvalidBlock(MonitorError):
    """A CentroidBlock that breaks the contract; ``reason`` is a short counter key."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


class ModelError(MonitorError):
    """Model inputs out of their physical range (health, mass, speed)."""


class ParamsError(MonitorError):
    """A screen description is malformed (unknown key, bad value)."""


class ScenarioError(MonitorError):
    """A scenario that cannot be simulated (bad group, health, times)."""


class ConfigError(MonitorError):
    """A settings file that cannot be used (bad TOML, unknown key, wrong type)."""


class RecordingError(MonitorError):
    """The file cannot be read as MCAP at all."""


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
