"""What the sensor check weighs: its settings, one block's evidence on a screen's sensors, its verdicts.

:class:`Evidence` is gathered per block by the accelerometer front end
(:mod:`monitor.pipeline.accel`) and summed per verdict by
:class:`~monitor.diagnosis.sensor_check.SensorJudge`.

>>> from monitor.dsp.fusion import Disagreement
>>> s = Sum()
>>> s.add(Disagreement(1.0, 100.0, 100.0)); s.add(Disagreement(3.0, 300.0, 300.0))
>>> round(s.ratio, 3)
0.1
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..dsp.fusion import Disagreement
from ..errors import ConfigError

__all__ = ["SensorSettings", "Change", "Evidence", "Sum"]


@dataclass(frozen=True)
class SensorSettings:
    """The ``[sensors]`` settings: DC removal and the sensor check."""

    highpass_hz: float = 1.0  # gravity and offsets are removed below this, Hz
    judge_s: float = 1.0  # s of samples per verdict
    max_disagreement: float = 0.10  # relative RMS miss beyond which a sensor is left out (±5 % sensors: < 0.08)
    agree_again: float = 0.05  # ... and below which it counts toward being taken back
    agree_intervals: int = 5  # verdicts in a row below agree_again to take a sensor back
    settle_s: float = 1.0  # after a (re)start, s before the first verdict (filters settle)
    min_motion: float = 0.5  # m/s² RMS: a screen moving less (stopped) is not judged
    step_disagreement: float = 0.01  # relative RMS miss beyond a sensor's usual one that names it (three verdicts in a row)
    usual_s: float = 300.0  # s over which a sensor's usual miss is averaged (sensor_usual.py)
    sensitivity_tolerance: float = 0.003  # ± relative per axis after [mounting]; within it, the fit allows for it (0: off)

    def __post_init__(self) -> None:
        for name in ("highpass_hz", "judge_s", "max_disagreement", "agree_again", "settle_s", "min_motion",
                     "step_disagreement", "usual_s", "sensitivity_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"[sensors] {name} must be a finite number >= 0, got {v!r}")
        if not (0 < self.highpass_hz <= 5.0 and self.judge_s > 0 and 0 < self.agree_again <= self.max_disagreement
                and 0 < self.step_disagreement and self.usual_s >= self.judge_s and self.sensitivity_tolerance <= 0.2):
            raise ConfigError("[sensors] need 0 < highpass_hz <= 5, judge_s > 0, 0 < agree_again <= max_disagreement, "
                              "step_disagreement > 0, usual_s >= judge_s, sensitivity_tolerance <= 0.2")
        if isinstance(self.agree_intervals, bool) or not isinstance(self.agree_intervals, int) or \
                self.agree_intervals < 1:
            raise ConfigError(f"[sensors] agree_intervals must be an integer >= 1, got {self.agree_intervals!r}")


@dataclass(frozen=True)
class Change:
    name: str
    good: bool  # False: left out from now on; True: taken back
    reason: str  # why it was left out ("" when taken back; FORGOTTEN when gone for good)


@dataclass(frozen=True)
class Evidence:
    """One block's evidence on the sensors of one screen."""

    full: Disagreement | None  # the good sensors' fit to one rigid motion
    without: Mapping[str, Disagreement]  # per good sensor: the fit of the other good ones
    predicted: Mapping[str, Disagreement]  # per sensor: its miss against the good ones without it
    rocking: Mapping[str, float]  # per good sensor: how much the others' motion rocks
    level: Mapping[str, float]  # per sensor: energy of its (corrected, high-passed) reading
    dc: Mapping[str, np.ndarray]  # per sensor: the mean of what the high-pass removed (gravity, offset), m/s²
    pairs: Mapping[tuple[str, str], Disagreement] = field(default_factory=dict)  # the fit without two good ones
    everyone: Disagreement | None = None  # every present sensor's fit, the left-out ones too
    rattle: Mapping[str, np.ndarray] = field(default_factory=dict)  # per sensor: its energy far above the speed
    # per sample, in each cycle of the speed ((m/s²)²)
    pinned: Mapping[str, int] = field(default_factory=dict)  # per sensor: samples at a rail (sensor_clipping.py)


@dataclass
class Sum:
    """Energies of misses, predictions and readings summed over a verdict's blocks."""

    miss: float = 0.0
    predicted: float = 0.0
    own: float = 0.0

    def add(self, d: Disagreement) -> None:
        self.miss, self.predicted, self.own = self.miss + d.miss, self.predicted + d.predicted, self.own + d.own

    @property
    def ratio(self) -> float:
        return Disagreement(self.miss, self.predicted, self.own).ratio
