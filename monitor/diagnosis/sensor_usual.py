"""Each sensor's usual disagreement with the others, learned, and the step above it that names a sensor.

A calibrated sensor misses the rigid motion of the others by a few tenths of a per cent (its
sensitivity and position errors, noise), an uncalibrated one by a few per cent. A sensor that loses
5 % of its gain, or clips, stays inside the absolute limit ``max_disagreement`` (10 %, for ±5 %
sensors), yet it spoils the fault's rocking, a few per cent of the main motion, and the screen would
read healthy. So each good sensor's miss is also held against its own usual one: an exponential
average of its verdicts (each weighs ``alpha`` = ``judge_s / usual_s``) while it stays within
``step`` of it; one below it weighs ``DOWN`` (a quarter): what raises a miss (the small motion of a
start-up ramp, noise, a knock) passes, so the lower miss is the sensor's, and the usual learned from a
screen started from rest comes down to it within a few verdicts rather than a few ``usual_s``. Beyond that
step, or beyond the absolute limit, in ``IN_A_ROW`` (three) verdicts in a row the sensor is named
(:meth:`Usual.blames`): never by one or two, which a knock (a rock striking near the sensor) can spoil, two
when its ringing straddles a verdict's end (two had named a sensor knocked every 7 s at that moment, every time). The good set's own fit is learned the same way; a block
whose fit (or one sensor) is worse than that by the step is in doubt (:meth:`Usual.doubt`): the front end does not
analyse it, and the screen is ``unknown`` until the check tells which sensor it is. A sensor wrong from
its first verdict has that as its usual: only the absolute limit names it.

>>> u = Usual(step=0.02, alpha=0.5)
>>> u.learn({"a": 0.004, "b": 0.006}, 0.005); u.learn({"a": 0.006, "b": 0.006}, 0.005)
>>> round(u.limit(["a"], 0.10), 3), u.limit(["c"], 0.10), u.doubt(0.03, {}), u.doubt(0.02, {"a": 0.01})
(0.025, 0.1, 'the good sensors fit one rigid motion to 3.0% (usually 0.5%)', '')
>>> u.doubt(0.005, {"b": 0.03}), u.agrees("a", 0.012, 0.05), u.agrees("a", 0.02, 0.05)
("b misses the others' rigid motion by 3.0% (usually 0.6%)", True, False)
>>> u.next_verdict(); first = u.blames(["a"], 0.05, 0.10)
>>> u.next_verdict(); second = u.blames(["a"], 0.05, 0.10)   # a knock at a verdict's end spoils two
>>> u.next_verdict(); first, second, u.blames(["a"], 0.05, 0.10)   # three verdicts in a row
(False, False, True)
>>> u.next_verdict(); u.next_verdict(); u.blames(["a"], 0.05, 0.10)   # not the verdicts before: a knock
False
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

__all__ = ["Usual", "DOWN", "IN_A_ROW"]

DOWN = 0.25  # the weight of a verdict below the usual miss: a start-up ramp, noise or a knock only raise a miss
IN_A_ROW = 3  # verdicts in a row beyond the limit that name a sensor: a knock's ringing can straddle two


@dataclass
class Usual:
    """The usual misses of one screen's sensors (learned state); ``step`` and ``alpha`` as above."""

    step: float
    alpha: float
    sensors: dict[str, float] = field(default_factory=dict)  # per sensor: its usual miss (relative RMS)
    fit: float | None = None  # the good set's usual fit to one rigid motion (None: not learned for this set)
    _stepped: tuple[str, ...] = ()  # the sensors this verdict found beyond their usual miss
    _before: tuple[tuple[str, ...], ...] = ()  # ... and the IN_A_ROW - 1 verdicts before, the latest last

    def learn(self, predicted: Mapping[str, float], fit: float | None) -> None:
        """One verdict in which no sensor was left out: each good sensor's miss and the good set's fit."""
        for k, r in predicted.items():
            self.sensors[k] = self._moved(self.sensors.get(k), r)
        if fit is not None:
            self.fit = self._moved(self.fit, fit)

    def _moved(self, usual: float | None, r: float) -> float:
        if usual is None:
            return r
        if r > usual + self.step:
            return usual  # a step is not learned
        return usual + (max(self.alpha, DOWN) if r < usual else self.alpha) * (r - usual)

    def limit(self, names: Sequence[str], absolute: float) -> float:
        """The miss beyond which ``names`` are blamed: their usual one plus the step, at most ``absolute``."""
        usual = [self.sensors[k] for k in names if k in self.sensors]
        return min(absolute, max(usual) + self.step) if usual and len(usual) == len(names) else absolute

    def next_verdict(self) -> None:
        """A verdict begins: what the last one found becomes the one before."""
        self._before, self._stepped = (*self._before, self._stepped)[1 - IN_A_ROW:], ()

    def blames(self, names: Sequence[str], worst: float, absolute: float) -> bool:
        """Whether ``names``, missing by ``worst`` in this verdict, are to be left out: beyond their usual
        miss by the step (or beyond ``absolute``) in this verdict and the ``IN_A_ROW`` - 1 before."""
        self._stepped = tuple(sorted(names)) if worst > self.limit(names, absolute) else ()
        return bool(self._stepped) and self._before == (self._stepped,) * (IN_A_ROW - 1)

    def doubt(self, fit: float, predicted: Mapping[str, float]) -> str:
        """Why a block whose good sensors fit one rigid motion to ``fit``, each predicted by the others to
        ``predicted``, is worse than usual by the step (the fit, or the worst sensor); "" when it is not."""
        if self.fit is not None and fit > self.fit + self.step:
            return f"the good sensors fit one rigid motion to {fit:.1%} (usually {self.fit:.1%})"
        over = {k: r - self.sensors[k] for k, r in predicted.items() if k in self.sensors and r > self.sensors[k] + self.step}
        k = max(over, key=over.__getitem__, default=None)
        return "" if k is None else f"{k} misses the others' rigid motion by {predicted[k]:.1%} (usually {self.sensors[k]:.1%})"

    def agrees(self, name: str, ratio: float, agree_again: float) -> bool:
        """Whether a left-out sensor predicted to ``ratio`` agrees: under ``agree_again`` and within half the
        step of its usual miss (a sensor a few per cent off is not taken back to be left out again)."""
        return ratio < min(agree_again, self.sensors.get(name, agree_again) + 0.5 * self.step)

    def new_set(self) -> None:
        """The good set changed: its fit is learned afresh."""
        self.fit, self._stepped, self._before = None, (), ()
