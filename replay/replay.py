"""Offline replay as the ``replay`` package offers it; the engine is :func:`monitor.io.replay.replay`."""

from __future__ import annotations

from monitor.apps.progress import terminal_progress
from monitor.io.replay import FileReport, ReplayResult, replay

__all__ = ["replay", "ReplayResult", "FileReport", "terminal_progress"]
