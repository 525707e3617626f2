"""The diagnosis stage: per hop, the model fit, the trail of recent fits, the decision.

A window is judged in two halves, :meth:`Diagnoser.request` (the fit it needs)
and :meth:`Diagnoser.judge` (the verdict on that fit), so that the fits of many
screens' windows can be made together between them
(:meth:`~monitor.diagnosis.estimator.ModelEstimator.fit_many`,
:func:`~monitor.pipeline.judging.judge_hops`).
A window that is not steady running is ``unknown`` and not fitted. Otherwise the
five hypotheses are fitted (warm-started from the previous window's fit), each
group's χ² (÷ the window's Birge ratio) joins a trail of recent windows, and the
group with the least summed χ² is the location: A and D (or B and C) differ mainly in θz, which load moves
too, so one noisy window can leave them close.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..constants import GROUPS
from ..diagnosis.calibration import Calibration
from ..diagnosis.decision import Decision, DecisionSettings, decide, steady_reason, unknown
from ..diagnosis.estimator import Estimate, FitRequest, GroupFit, ModelEstimator
from ..dsp.window import WindowAmplitudes

__all__ = ["Diagnoser", "Diagnosis"]


@dataclass(frozen=True)
class Diagnosis:
    """One hop's verdict and the fit behind it (None when the window was not fitted)."""

    decision: Decision
    estimate: Estimate | None = None
    margin: float | None = None  # Δχ² of the runner-up group over the chosen one, summed over the trail
    best: GroupFit | None = None  # the fit of the chosen group (or of the window's own best)


class Diagnoser:
    """Fit, trail and decision for one screen."""

    def __init__(self, estimator: ModelEstimator, settings: DecisionSettings, drive_hz: float, trail: int):
        self.estimator, self.settings, self.drive_hz = estimator, settings, drive_hz
        self.trail_len = trail  # windows whose χ² are summed to locate a fault
        self.reset()

    def reset(self) -> None:
        self.estimate: Estimate | None = None  # the last window's fit (a warm start for the next)
        self.trail: deque[list[float]] = deque(maxlen=self.trail_len)

    def get(self) -> Estimate | None:
        return self.estimate

    def request(self, amp: WindowAmplitudes, cal: Calibration | None = None,
                cov: np.ndarray | None = None) -> FitRequest | Diagnosis:
        """The window's fit to make (from the last window's; ``cal``: the screen's commissioning, None: the
        nominal model; ``cov``: the errors its sensor layout adds, :class:`FitRequest`), or its verdict when it
        is not fitted (not steady running)."""
        why = steady_reason(amp, self.drive_hz, self.settings)
        if why:
            return Diagnosis(unknown(why))
        return FitRequest(amp.z, amp.var, 2 * math.pi * amp.frequency_hz, self.estimate, cal, cov)

    def judge(self, est: Estimate | None) -> Diagnosis:
        """The verdict on the requested fit (None: it failed)."""
        if est is None:  # a degenerate window (no usable motion): not judged
            self.estimate = None
            return Diagnosis(unknown("the model fit failed on this window (degenerate motion)"))
        self.estimate = est
        self.trail.append([f.chi2 / est.scale for f in est.groups])
        summed = np.sum(self.trail, axis=0)
        order = np.argsort(summed)
        margin = float(summed[order[1]] - summed[order[0]])
        dec = decide(est, self.settings, GROUPS[int(order[0])])
        return Diagnosis(dec, est, margin, est.groups[GROUPS.index(dec.location or est.group)])
