"""The monitor daemon's options and counters, and the raw-block recording policy its options ask for.

>>> DaemonOptions().raw_ring() is None  # --record-raw '*': every raw block, as always
True
>>> DaemonOptions(record_raw="north-$*", ring_s=30).raw_ring().describe()
{'continuous': 'north-$*', 'ring_s': '30'}
>>> DaemonOptions(record_raw="none").raw_ring().continuous("north-1")
False
>>> DaemonOptions(record_raw="none", ring_s=-1).raw_ring()
Traceback (most recent call last):
...
monitor.errors.ConfigError: --ring-s must be a number >= 0, got -1
>>> DaemonOptions(record_raw="a b").raw_ring()
Traceback (most recent call last):
...
monitor.errors.ConfigError: --record-raw 'a b': a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards *, $* or **
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError
from ..io.contract import DEFAULT_PREFIX
from ..io.raw_policy import RawRing
from .shedding import ShedSettings
from .subset import ALL_SCREENS, NO_SCREENS, continuous_screens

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
    worker: tuple[int, int] = (0, 1)  # (k, N): this process serves the screens share_of(id, N) == k (live/subset.py)
    record_raw: str = ALL_SCREENS  # the screens whose raw blocks are all recorded (a key expression, or none)
    ring_s: float = 60.0  # the others': the sample time held in memory, and recorded after each alert
    ring_screen_bytes: int = 32 << 20  # the ring's bound per screen
    ring_bytes: int = 1 << 30  # and over all screens
    shed: ShedSettings | None = field(default_factory=ShedSettings)  # None: never shed screens (live/shedding.py)
    never_shed: str = NO_SCREENS  # the screens kept whatever the load (a key expression, or none)

    def raw_ring(self) -> RawRing | None:
        """The ring of the screens outside ``record_raw`` (None for every screen); raises :class:`ConfigError`."""
        if not (isinstance(self.ring_s, (int, float)) and 0 <= self.ring_s < float("inf")):
            raise ConfigError(f"--ring-s must be a number >= 0, got {self.ring_s!r}")
        if not (self.ring_bytes > 0 and self.ring_screen_bytes > 0):
            raise ConfigError(f"--ring-mb must be > 0, got {self.ring_bytes / (1 << 20)!r} MB overall, "
                              f"{self.ring_screen_bytes / (1 << 20)!r} MB per screen")
        screens, continuous = continuous_screens(self.record_raw)
        if screens in ("*", "**"):
            return None
        return RawRing(continuous, self.ring_s, self.ring_screen_bytes, self.ring_bytes, screens)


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
    largest_batch: int = 0  # the most payloads the worker took from its queue at once (1: never a backlog)
    published: Counter[str] = field(default_factory=Counter)  # messages published, by leaf
