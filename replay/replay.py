"""Offline replay as the ``replay`` package offers it; the engine is :func:`monitor.io.replay.replay`."""

from __future__ import annotations

import sys
from collections.abc import Callable

from monitor.io.replay import FileReport, ReplayResult, replay

__all__ = ["replay", "ReplayResult", "FileReport", "progress_bar"]


def progress_bar(label: str) -> Callable[[int, int], None]:
    """A one-line progress bar on standard error."""

    def show(done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        print(f"\r{label} [{bar:<30}] {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

    return show
