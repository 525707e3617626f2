"""Which accelerometers to trust: each is judged by how well the others predict it.

Every ``judge_s`` of samples the :class:`SensorJudge` weighs the evidence (:class:`Evidence`, summed
over the blocks): the suspect is the good sensor without which the others fit one rigid motion best
(where several do equally well, as sensors on one plane do for the axis normal to it, the one without
which the screen rocks least: a screen's rocking is a few per cent of its main motion); it is left out
when the others then predict it worse than ``max_disagreement`` (relative RMS), or than its own usual
miss by ``step_disagreement``, in three verdicts in a row (:mod:`.sensor_usual`; a knock can spoil two).
A sensor that reads almost nothing while the others move is left out as dead without any of this. One
per verdict: a bad sensor spoils every set it is in, so it is found by leaving it out, never by how
badly it predicts the others. A left-out sensor is taken back after ``agree_intervals`` verdicts in a
row in which the good ones predict it better than ``agree_again`` (one the good ones cannot predict:
while all present sensors fit that well) and it does not rattle. Missing from the blocks for ``judge_s``, clipping
(:mod:`.sensor_clipping`) or rattling (:mod:`.sensor_rattle`: ``RATTLE``× the others' energy far above the speed in its
typical cycle, twice in a row: a loose sensor rattles in every cycle, a knock strikes in a few), it is
left out. Two verdicts in a row pointing at the one pair whose absence explains a misfit that no one
sensor's does leave both out; at three that disagree (no redundancy), all. While the screen hardly
moves (below ``min_motion``) nothing is judged.

>>> from monitor.dsp.fusion import Disagreement
>>> j = SensorJudge(SensorSettings(judge_s=1.0, settle_s=0.0), fs=100.0)
>>> fit, bad = Disagreement(0.01, 400.0, 400.0), Disagreement(300.0, 400.0, 400.0)
>>> ev = Evidence(bad, {"a": bad, "b": bad, "c": bad, "d": fit},
...               {"a": fit, "b": fit, "c": fit, "d": Disagreement(400.0, 400.0, 0.0)},
...               {"a": 0.9, "b": 0.9, "c": 0.9, "d": 0.01}, {"a": 400.0, "b": 400.0, "c": 400.0, "d": 0.1}, {})
>>> j.update(("a", "b", "c", "d"), ev, 100)
[Change(name='d', good=False, reason='reads almost no motion (dead or disconnected)')]
>>> sorted(j.good), j.bad
(['a', 'b', 'c'], {'d': 'reads almost no motion (dead or disconnected)'})
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .sensor_clipping import clipping
from .sensor_evidence import Change, Evidence, SensorSettings, Sum
from .sensor_rattle import rattler, rattling
from .sensor_ties import break_tie
from .sensor_usual import Usual

__all__ = ["SensorSettings", "SensorJudge", "Change", "Evidence", "NO_DATA", "FORGOTTEN"]

FORGET_S = 60.0  # s: a left-out sensor absent from the blocks this long is forgotten (its alert cleared)
FORGOTTEN = "no longer in the blocks: forgotten"
NO_DATA = "sends no data"  # why a sensor missing from the blocks for judge_s is left out


@dataclass
class SensorJudge:
    """The good set of one screen's sensors (learned state), under ``settings``."""

    settings: SensorSettings
    fs: float
    good: set[str] = field(default_factory=set)
    bad: dict[str, str] = field(default_factory=dict)  # left out: name -> why
    ratios: dict[str, float] = field(default_factory=dict)  # each sensor's last verdict: relative RMS miss
    _agreed: dict[str, int] = field(default_factory=dict)  # a left-out sensor's verdicts in a row below agree_again
    _absent: dict[str, int] = field(default_factory=dict)  # a good sensor's samples missing in a row
    usual: Usual = field(init=False)  # each sensor's usual miss, and the good set's usual fit
    _dc: dict[str, np.ndarray] = field(default_factory=dict)  # per sensor: its reading's DC (m/s²) × samples
    _rocking: dict[str, float] = field(default_factory=dict)  # per good sensor: the others' rocking, summed
    _level: dict[str, float] = field(default_factory=dict)  # per sensor: its reading's energy, summed
    _rattle: dict[str, list[np.ndarray]] = field(default_factory=dict)  # per sensor: its energy far above the speed, per cycle
    _pinned: dict[str, float] = field(default_factory=dict)  # per sensor: its samples at a rail, summed
    _sums: dict[tuple[str, str], Sum] = field(default_factory=dict)  # (what, sensor) -> energies
    _rattler: str = ""  # the sensor that rattled in the last verdict
    _doubt: tuple[str, ...] = ()  # the sensors last verdict would have left out together (acted on twice)
    _n: int = 0
    _settle: int = 0

    def __post_init__(self) -> None:
        self.usual = Usual(self.settings.step_disagreement, self.settings.judge_s / self.settings.usual_s)
        self.reset()

    def reset(self) -> None:
        """A (re)start: the sums start again after the settling; verdicts stand."""
        self._settle = int(self.settings.settle_s * self.fs)
        self.reset_sums()

    def reset_sums(self) -> None:
        """Start the next verdict's sums."""
        self._n = 0
        for sums in (self._sums, self._dc, self._rocking, self._level, self._rattle, self._pinned):
            sums.clear()

    def update(self, present: tuple[str, ...], evidence: Evidence, n: int) -> list[Change]:
        """One block of ``n`` samples from sensors ``present``; returns the changes of the good set."""
        gone = (self.good | set(self.bad)) - set(present)
        for name in gone:  # a dropped packet is not a dead sensor: judge_s of silence is
            self._absent[name] = self._absent.get(name, 0) + n
        changes = [self.leave_out(name, NO_DATA) for name in sorted(self.good & gone)
                   if self._absent[name] >= self.settings.judge_s * self.fs]
        for name in sorted(set(self.bad) & gone):  # taken off the unit (renamed, removed): forgotten
            if self._absent[name] >= FORGET_S * self.fs:
                del self.bad[name], self._absent[name]
                self.ratios.pop(name, None), self._agreed.pop(name, None)
                changes.append(Change(name, True, FORGOTTEN))
        for name in present:
            self._absent.pop(name, None)
        self.good |= {name for name in present if name not in self.bad}  # a new sensor is trusted at first
        if changes:
            self.reset_sums()  # the sums were of another good set
        if self._settle > 0:
            self._settle -= n
            return changes
        parts = [("without", evidence.without), ("predicted", evidence.predicted),
                 ("pair", {"+".join(k): d for k, d in evidence.pairs.items()}),
                 ("full", {"": evidence.full} if evidence.full is not None else {}),
                 ("everyone", {"": evidence.everyone} if evidence.everyone is not None else {})]
        for what, by_name in parts:
            for name, d in by_name.items():
                self._sums.setdefault((what, name), Sum()).add(d)
        for sums, got in ((self._rocking, evidence.rocking), (self._level, evidence.level),
                          (self._pinned, evidence.pinned)):
            for name, v in got.items():
                sums[name] = sums.get(name, 0.0) + v
        for name, cycles in evidence.rattle.items():
            self._rattle.setdefault(name, []).append(cycles)
        for name, dc in evidence.dc.items():
            self._dc[name] = self._dc.get(name, 0.0) + n * dc
        self._n += n
        if self._n >= self.settings.judge_s * self.fs:
            changes += self._verdict(present)
        return changes

    def _verdict(self, present: tuple[str, ...]) -> list[Change]:
        s, sums = self.settings, self._sums
        self.usual.next_verdict()
        predicted = {k: v for (what, k), v in sums.items() if what == "predicted" and k in present}
        level = sorted(v for k, v in self._level.items() if k in present)
        fits = [v.ratio for (what, _), v in sums.items() if what in ("full", "without", "pair", "everyone")] or \
            [v.ratio for v in predicted.values()]
        # judged only while the box moves; blamed and taken back only while some sensors agree on one
        # rigid motion (not noise alone); a dead one needs no agreement
        moving = bool(level) and level[len(level) // 2] >= s.min_motion**2 * self._n
        agreed = moving and min(fits, default=1.0) < s.agree_again
        changes = (self._dead(present) or self._clipping(present) or self._rattling(present)) if moving else []
        doubt, self._doubt = self._doubt, ()
        if moving and not agreed and not changes:
            changes = self._untold(doubt)
        if agreed:
            self.ratios.update({k: v.ratio for k, v in predicted.items()})
            changes = changes or self._suspect(predicted, doubt)
            if not changes:
                self.usual.learn({k: v.ratio for k, v in predicted.items() if k in self.good},
                                 full.ratio if (full := sums.get(("full", ""))) is not None else None)
            everyone = sums.get(("everyone", ""))  # judges a sensor the others alone cannot predict
            for k in [k for k in self.bad if k in predicted or everyone and k in present]:
                fit = predicted[k] if k in predicted else everyone
                agrees = fit and self.usual.agrees(k, fit.ratio, s.agree_again) and not rattling(self._rattle, k, self._n)
                self._agreed[k] = self._agreed.get(k, 0) + 1 if agrees else 0  # a rattle is not in the rigid band
                if self._agreed[k] >= s.agree_intervals:
                    del self.bad[k]
                    self.good.add(k)
                    changes.append(Change(k, True, ""))
                    self.usual.new_set()
        self.reset_sums()
        return changes

    def _dead(self, present: tuple[str, ...]) -> list[Change]:
        """A good sensor reading under 1 % of the others' median energy: dead, whatever the geometry."""
        level = {k: v for k, v in self._level.items() if k in present}
        if len(level) < 2:
            return []
        k = min((k for k in level if k in self.good), key=level.__getitem__, default=None)
        others = sorted(v for name, v in level.items() if name != k)
        if k is None or level[k] >= 0.01 * others[len(others) // 2]:
            return []
        return [self.leave_out(k, "reads almost no motion (dead or disconnected)")]

    def _clipping(self, present: tuple[str, ...]) -> list[Change]:
        """A good sensor pinned at a rail in more than ``PIN_SHARE`` of the verdict's samples (sensor_clipping.py)."""
        got = clipping({k: v for k, v in self._pinned.items() if k in self.good and k in present}, self._n)
        return [self.leave_out(*got)] if got else []

    def _rattling(self, present: tuple[str, ...]) -> list[Change]:
        """A good sensor that rattles (sensor_rattle.py) twice in a row: loose, whatever the layout."""
        got = rattler({k: v for k, v in self._rattle.items() if k in present}, self.good, self._n)
        last, self._rattler = self._rattler, got[0] if got else ""
        if got is None or last != got[0]:  # twice in a row: a step (a flip, a sensor dying) rattles once
            return []
        return [self.leave_out(got[0], f"rattles: {got[1]:.0f}× the others' noise far above the running speed (loose?)")]

    def _suspect(self, predicted: dict[str, Sum], doubt: tuple[str, ...]) -> list[Change]:
        """The good sensor whose absence leaves the best rigid fit, if the rest predict it badly; when
        that cannot be told among several, all of them."""
        without = {k: v for (what, k), v in self._sums.items() if what == "without" and k in self.good
                   and math.isfinite(v.ratio)}
        if not without:
            return []  # too few good sensors to tell a bad one from the rest
        full = self._sums.get(("full", ""))
        best = min(v.ratio for v in without.values())
        if best > self.settings.agree_again and any(what == "pair" for what, _ in self._sums):
            return self._pair(doubt)  # no one sensor explains it: two at once, or wait
        # tied: nearer the best than the whole set's fit (a 3 % weak one of eight misfits the eight by 0.9 %)
        tie = 0.5 * min(self.settings.agree_again, self.settings.step_disagreement, full.ratio - best if full else 1.0)
        ties = break_tie([k for k in without if without[k].ratio <= best + tie], self._rocking, self._dc, self._n)
        if len(ties) > 2:
            return []  # no one sensor (or pair) explains it: noise or a transient, not a sensor
        worst = max((predicted[k].ratio for k in ties if k in predicted), default=0.0)
        if not self.usual.blames(ties, worst, self.settings.max_disagreement) or \
                (full and min(without[k].ratio for k in ties) >= full.ratio):
            return []
        return self._blame(ties, worst)

    def _blame(self, ties: list[str], worst: float) -> list[Change]:
        """Leave out the one sensor, or all those the layout cannot tell apart."""
        if len(ties) == 1:
            return [self.leave_out(ties[0], f"disagrees with the rigid-body motion of the others by {worst:.0%}")]
        names = " or ".join(sorted(ties))
        return [self.leave_out(k, f"or another of {names} disagrees with the others by {worst:.0%} "
                                   "(the layout cannot tell which)") for k in sorted(ties)]

    def _untold(self, doubt: tuple[str, ...]) -> list[Change]:
        """Good sensors that disagree with no redundancy to tell which is wrong: all of them."""
        full = self._sums.get(("full", ""))
        if full is None or full.ratio <= self.settings.max_disagreement or \
                any(what == "without" for what, _ in self._sums):
            return []
        return self._blame(sorted(self.good), full.ratio) if self._again(tuple(sorted(self.good)), doubt) else []

    def _again(self, group: tuple[str, ...], doubt: tuple[str, ...]) -> bool:
        """Two verdicts in a row point at ``group`` (the first may be a dead sensor's filter transient)."""
        self._doubt = group
        return group == doubt

    def _pair(self, doubt: tuple[str, ...]) -> list[Change]:
        """Two good sensors wrong at once: the one pair without which the others fit one rigid motion."""
        fits = {k: v.ratio for (what, k), v in self._sums.items() if what == "pair"}
        fits = {k: r for k, r in fits.items() if all(n in self.good for n in k.split("+"))}
        best = sorted(fits, key=fits.__getitem__)
        if not best or fits[best[0]] >= self.settings.agree_again or \
                len(best) > 1 and fits[best[1]] <= fits[best[0]] + 0.5 * self.settings.agree_again:
            return []  # none fits, or the layout cannot tell which pair
        a, b = best[0].split("+")
        if not self._again((a, b), doubt):
            return []
        return [self.leave_out(a, f"disagrees with the rigid-body motion of the others, as {b} does"),
                self.leave_out(b, f"disagrees with the rigid-body motion of the others, as {a} does")]

    def leave_out(self, name: str, why: str) -> Change:
        """Leave ``name`` out of the good set from now on (``why``: its alert's reason)."""
        self.good.discard(name)
        self.bad[name], self._agreed[name] = why, 0
        self.usual.new_set()
        return Change(name, False, why)
