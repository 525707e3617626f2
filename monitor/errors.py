"""The project's one exception family: every error a user can cause is a :class:`MonitorError`.

Each is also a ``ValueError`` (bad input). The command-line tools turn any of them
into one line ``error: ...`` and exit code 2.

>>> issubclass(ModelError, MonitorError) and issubclass(ModelError, ValueError)
True
"""

from __future__ import annotations

__all__ = ["MonitorError", "InvalidBlock", "ModelError", "ParamsError", "ScenarioError", "ConfigError",
           "RecordingError"]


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
