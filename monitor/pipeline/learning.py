"""A commissioning screen's hop: the window kept (or commissioning refused), and the learned baseline when
it has enough steady running (:class:`~monitor.diagnosis.commissioning.Commissioning`)."""

from __future__ import annotations

import logging
import math

from ..diagnosis.as_built import Window
from ..diagnosis.baseline import Baseline
from ..diagnosis.commissioning import Commissioning
from ..diagnosis.estimator import ModelEstimator
from ..dsp.window import WindowAmplitudes
from .diagnoser import Diagnosis

__all__ = ["learn"]

log = logging.getLogger("monitor.pipeline")


def learn(learner: Commissioning, estimator: ModelEstimator, screen_id: str, time: float, amp: WindowAmplitudes,
          diag: Diagnosis) -> Baseline | None:
    """The hop at UNIX ``time`` (its amplitudes and verdict) to ``learner``: the learned baseline once it has
    enough, else None (a refusal is logged once)."""
    dec, est = diag.decision, diag.estimate
    window = None if est is None else Window(
        amp.z, amp.var, 2 * math.pi * amp.frequency_hz, est.group, est.health,
        1.0 - est.chi2_fault / est.chi2_healthy if est.chi2_healthy > 0 else 0.0)
    note = f"group {dec.location} at {dec.health:.0%}" if dec.location and dec.health is not None else ""
    was_refused = bool(learner.refused)
    if not learner.update(dec.state, window, note, dec.unexplained):
        if learner.refused and not was_refused:
            log.warning("%s: commissioning refused: %s", screen_id, learner.refused)
        return None
    learned = learner.finish(estimator, time)
    if learned is None:
        log.warning("%s: commissioning refused: %s", screen_id, learner.refused)
        return None
    log.info("%s: commissioned from %.0f s of steady running; %.1f %% from the drawing", screen_id,
             learned.learned_from_s, 100 * (learned.deviation or 0.0))
    return learned
