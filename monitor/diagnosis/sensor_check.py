"""Which accelerometers to trust: each is judged by how well the others predict it.

Every ``judge_s`` of samples the :class:`SensorJudge` takes each sensor's
disagreement with the rigid-body motion of the others
(:class:`~monitor.dsp.fusion.Disagreement`, summed over the blocks): the
worst good sensor above ``max_disagreement`` is left out (one per verdict, since
a bad sensor also spoils the prediction of the good ones); a left-out sensor is
taken back after ``agree_intervals`` verdicts in a row below ``agree_again``. A
sensor missing from a block is left out at once. While the screen hardly moves
(predicted motion below ``min_motion``) nothing is judged.

>>> from monitor.dsp.fusion import Disagreement
>>> j = SensorJudge(SensorSettings(judge_s=1.0, settle_s=0.0), fs=100.0)
>>> ok, dead = Disagreement(0.01, 400.0, 400.0), Disagreement(400.0, 400.0, 0.0)
>>> j.update(("a", "b", "c", "d"), {"a": ok, "b": ok, "c": ok, "d": dead}, 100)
[Change(name='d', good=False, reason='reads almost no motion (dead or disconnected)')]
>>> sorted(j.good), j.bad
(['a', 'b', 'c'], {'d': 'reads almost no motion (dead or disconnected)'})
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..dsp.fusion import Disagreement
from ..errors import ConfigError

__all__ = ["SensorSettings", "SensorJudge", "Change"]


@dataclass(frozen=True)
class SensorSettings:
    """The ``[sensors]`` settings: DC removal and the sensor check."""

    highpass_hz: float = 1.0  # gravity and offsets are removed below this, Hz
    judge_s: float = 1.0  # s of samples per verdict
    max_disagreement: float = 0.15  # relative RMS miss beyond which a sensor is left out
    agree_again: float = 0.08  # ... and below which it counts toward being taken back
    agree_intervals: int = 5  # verdicts in a row below agree_again to take a sensor back
    settle_s: float = 1.0  # after a (re)start, s before the first verdict (filters settle)
    min_motion: float = 0.5  # m/s² RMS: a screen moving less (stopped) is not judged

    def __post_init__(self) -> None:
        for name in ("highpass_hz", "judge_s", "max_disagreement", "agree_again", "settle_s", "min_motion"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"[sensors] {name} must be a finite number >= 0, got {v!r}")
        if not (0 < self.highpass_hz <= 5.0 and self.judge_s > 0 and 0 < self.agree_again <= self.max_disagreement):
            raise ConfigError("[sensors] need 0 < highpass_hz <= 5, judge_s > 0, "
                              "0 < agree_again <= max_disagreement")
        if isinstance(self.agree_intervals, bool) or not isinstance(self.agree_intervals, int) or \
                self.agree_intervals < 1:
            raise ConfigError(f"[sensors] agree_intervals must be an integer >= 1, got {self.agree_intervals!r}")


@dataclass(frozen=True)
class Change:
    name: str
    good: bool  # False: left out from now on; True: taken back
    reason: str  # why it was left out ("" when taken back)


@dataclass
class _Tally:
    miss: float = 0.0
    predicted: float = 0.0
    own: float = 0.0
    agreed: int = 0  # verdicts in a row below agree_again (a left-out sensor)


@dataclass
class SensorJudge:
    """The good set of one screen's sensors (learned state), under ``settings``."""

    settings: SensorSettings
    fs: float
    good: set[str] = field(default_factory=set)
    bad: dict[str, str] = field(default_factory=dict)  # left out: name -> why
    _tally: dict[str, _Tally] = field(default_factory=dict)
    _n: int = 0
    _settle: int = 0

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """A (re)start: the sums start again after the settling; verdicts stand."""
        self._settle = int(self.settings.settle_s * self.fs)
        self.reset_sums()

    def update(self, present: tuple[str, ...], misses: Mapping[str, Disagreement], n: int) -> list[Change]:
        """One block of ``n`` samples from sensors ``present``; returns the changes of the good set."""
        changes = [self._leave_out(name, "sends no data") for name in sorted(self.good - set(present))]
        for name in present:
            if name not in self.good and name not in self.bad:
                self.good.add(name)  # a new sensor is trusted until it disagrees
            self._tally.setdefault(name, _Tally())
        if self._settle > 0:
            self._settle -= n
            return changes
        for name, d in misses.items():
            t = self._tally[name]
            t.miss, t.predicted, t.own = t.miss + d.miss, t.predicted + d.predicted, t.own + d.own
        self._n += n
        if self._n >= self.settings.judge_s * self.fs:
            changes += self._verdict(present)
        return changes

    def _verdict(self, present: tuple[str, ...]) -> list[Change]:
        s, n = self.settings, self._n
        judged = {k: t for k, t in self._tally.items() if k in present and t.predicted > 0}
        moving = bool(judged) and sorted(t.predicted / n for t in judged.values())[len(judged) // 2] >= s.min_motion**2
        changes = []
        if moving:
            ratio = {k: Disagreement(t.miss, t.predicted, t.own).ratio for k, t in judged.items()}
            worst = max((k for k in ratio if k in self.good), key=ratio.__getitem__, default=None)
            if worst is not None and ratio[worst] > s.max_disagreement:
                t = judged[worst]
                why = ("reads almost no motion (dead or disconnected)" if t.own < 0.01 * t.predicted else
                       f"disagrees with the rigid-body motion of the others by {ratio[worst]:.0%}")
                changes.append(self._leave_out(worst, why))
            for k in [k for k in self.bad if k in ratio]:
                t = self._tally[k]
                t.agreed = t.agreed + 1 if ratio[k] < s.agree_again else 0
                if t.agreed >= s.agree_intervals:
                    del self.bad[k]
                    self.good.add(k)
                    changes.append(Change(k, True, ""))
        self.reset_sums()
        return changes

    def reset_sums(self) -> None:
        """Start the next verdict's sums."""
        self._n = 0
        for t in self._tally.values():
            t.miss = t.predicted = t.own = 0.0

    def _leave_out(self, name: str, why: str) -> Change:
        self.good.discard(name)
        self.bad[name] = why
        self._tally.setdefault(name, _Tally()).agreed = 0
        return Change(name, False, why)
