"""What callers may read of one screen: a frozen copy, taken by :meth:`monitor.Pipeline.snapshot`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..diagnosis.baseline import Baseline
from ..records import Alert, Features

__all__ = ["ScreenSnapshot"]


@dataclass(frozen=True)
class ScreenSnapshot:
    """One screen's counters and latest results; later blocks do not change a snapshot."""

    screen_id: str
    fs: float  # Hz, the current sampling rate
    blocks: int  # blocks accepted
    samples: int  # samples accepted, per channel
    gaps: int  # gaps in the samples (each restarted the signal)
    rejected: Mapping[str, int]  # blocks of this screen refused, by reason
    stale: bool  # sensor_stale is active
    t_first: float | None  # UNIX s of the first sample accepted
    t_last: float | None  # UNIX s just after the last sample processed
    latest: Features | None  # the last hop's features
    active_alerts: tuple[Alert, ...]  # by kind, in the order they were raised
    baseline: Baseline  # the Δθz_pp reference in use
    learning_baseline: bool  # commissioning is under way
    learning_aborted: str  # why commissioning stopped without a baseline ("" if it did not)
    alerts_raised: int  # alerts raised so far (not counting level changes and clears)
    tolerance: str = ""  # accelerometers with [sensors] sensitivity_tolerance: whether the fit allows for it, why
