"""The monitor daemon's options and counters."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..io.contract import DEFAULT_PREFIX
from .subset import ALL_SCREENS

__all__ = ["DaemonOptions", "Counters"]


@dataclass
class DaemonOptions:
    prefix: str = DEFAULT_PREFIX
    record_dir: Path | None = Path("monitor-recordings")
    rotate_bytes: int = 256 << 20
    rotate_s: float = 3600.0
    state_dir: Path | None = None  # learned baselines
    summary_every_s: float = 30.0
    queue_size: int = 20000
    max_queue_bytes: float = 256 << 20  # payload bytes queued; beyond, blocks are dropped (counted)
    max_ahead_s: float = 86400.0  # blocks whose t0 is further ahead of this clock: future_t0
    evict_after_s: float = 3600.0  # a screen silent this long (wall clock) is forgotten
    alerts_per_minute: int = 10  # published and logged per screen and kind; the rest counted
    screens: str = ALL_SCREENS  # the share of the fleet served: a key expression for the screen id (live/subset.py)
    failover: bool = False  # one of an active/standby group on the same screens (live/failover.py)
    worker: tuple[int, int] = (0, 1)  # (k, N): this process serves the screens worker_of(id, N) == k (live/subset.py)


@dataclass
class Counters:
    received: int = 0
    accepted: int = 0
    dropped_queue_full: int = 0
    callback_errors: int = 0
    worker_errors: int = 0
    worker_restarts: int = 0
    sink_errors: int = 0  # exceptions raised by a view of the fleet (live/sinks.py)
    worker_last_run: float = 0.0  # UNIX time the worker loop last went round
    dropped_at_stop: int = 0  # still queued when the stop's drain time ran out
    published: Counter[str] = field(default_factory=Counter)  # messages published, by leaf
