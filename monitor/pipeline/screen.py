"""All stages of one screen, in order: sequencer → demodulator → hop clock → diagnoser → features,
summary, alerts and the baseline.

Per block the :class:`~monitor.pipeline.sequencer.Sequencer` admits it (or
raises), the :class:`~monitor.dsp.demod.Demodulator` turns it into segments;
per segment the :class:`~monitor.pipeline.hop.HopClock` says whether a hop is
due; per hop the :class:`~monitor.pipeline.diagnoser.Diagnoser` judges the
window, :func:`~monitor.pipeline.features.build_features` describes it, the
summary policy and the alert state machine take it, and a baseline learner (if
any) may finish commissioning.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from ..diagnosis.alerts import SpringFaultTracker
from ..diagnosis.baseline import Baseline, BaselineLearner
from ..diagnosis.estimator import ModelEstimator
from ..dsp.demod import Demodulator
from ..dsp.window import amplitudes
from ..records import Alert, CentroidBlock, Features, Output
from .config import MonitorConfig
from .diagnoser import Diagnoser
from .features import build_features
from .hop import HopClock
from .sequencer import Sequencer
from .snapshot import ScreenSnapshot
from .summary import SummaryPolicy

__all__ = ["ScreenPipeline"]

log = logging.getLogger("monitor.pipeline")
OnBaseline = Callable[[str, Baseline], None]


class ScreenPipeline:
    """The stages of one screen; :meth:`update` takes its valid blocks in order."""

    def __init__(self, screen_id: str, fs: float, cfg: MonitorConfig, estimator: ModelEstimator,
                 baseline: Baseline, learner: BaselineLearner | None, on_baseline: OnBaseline | None = None):
        ps = cfg.pipeline
        self.screen_id, self.cfg, self.on_baseline = screen_id, cfg, on_baseline
        self.sequencer = Sequencer(screen_id, fs, cfg.alerts.stale_after_s)
        self.demod = self._demodulator(fs)
        self.hops = HopClock(ps.window_s, ps.hop_s)
        self.diagnoser = Diagnoser(estimator, cfg.decision, cfg.screen.drive_hz,
                                   max(3, int(3 * ps.window_s / ps.hop_s)))
        self.tracker = SpringFaultTracker(screen_id, cfg.alerts)
        self.summary = SummaryPolicy(screen_id)
        self.baseline, self.learner = baseline, learner
        self.t_ref: float | None = None  # UNIX time of sample k = 0
        self.latest: Features | None = None
        self.active: dict[str, Alert] = {}

    def _demodulator(self, fs: float) -> Demodulator:
        ps = self.cfg.pipeline
        return Demodulator(self.cfg.screen.drive_hz, fs, ps.kalman_bandwidth_hz, ps.segment_s)

    def reset_signal(self) -> None:
        """Forget the filter, the window and the warm start (start, gap, resync, new rate)."""
        self.demod.reset()
        self.hops.reset()
        self.diagnoser.reset()

    def update(self, block: CentroidBlock) -> list[Output]:
        """Process one valid block of this screen; raises ``InvalidBlock`` for a misplaced one."""
        adm = self.sequencer.update(block)
        if adm.new_rate:
            self.demod = self._demodulator(block.fs)
        if adm.new_rate or adm.restart:
            self.reset_signal()
        out: list[Output] = [*self._track(adm.alerts)]
        if self.demod.k == 0:
            self.t_ref = block.t0
        t_ref = block.t0 if self.t_ref is None else self.t_ref
        for end in self.demod.update(block.data):
            if self.hops.update(end):
                out += self._hop(t_ref + end.t_end)
        return out

    def mark_stale(self) -> list[Alert]:
        return self._track(self.sequencer.mark_stale())

    def _track(self, alerts: list[Alert]) -> list[Alert]:
        """Keep the active alert of each kind; returns ``alerts``."""
        for a in alerts:
            if a.active:
                self.active[a.kind] = a
            else:
                self.active.pop(a.kind, None)
        return alerts

    def _hop(self, time: float) -> list[Output]:
        amp = amplitudes(self.hops.rolling, self.demod.res)
        diag = self.diagnoser.update(amp)
        f = self.latest = build_features(self.screen_id, time, amp, diag, self.baseline)
        self.summary.update(f)
        dec = diag.decision
        alerts = self._track(self.tracker.update(time, dec.state, dec.location, dec.health))
        self._learn(time, dec.state, f.pp["theta_z"])
        return [f, *alerts]

    def _learn(self, time: float, state: str, theta_z_pp: float) -> None:
        if self.learner is None:
            return
        learned = self.learner.update(time, state, theta_z_pp)
        if learned is not None:
            self.baseline, self.learner = learned, None
            log.info("%s: baseline learned from %.0f s (theta_z_pp %.4e rad)", self.screen_id,
                     learned.learned_from_s, learned.theta_z_pp)
            if self.on_baseline is not None:
                self.on_baseline(self.screen_id, learned)

    def snapshot(self) -> ScreenSnapshot:
        seq = self.sequencer
        t_last = None if self.t_ref is None else self.t_ref + self.demod.k / self.demod.fs
        learner = self.learner
        return ScreenSnapshot(
            screen_id=self.screen_id, fs=seq.fs, blocks=seq.blocks, samples=seq.samples, gaps=seq.gaps,
            rejected=dict(seq.rejected), stale=seq.stale, t_first=seq.t_first, t_last=t_last,
            latest=self.latest, active_alerts=tuple(self.active.values()), baseline=self.baseline,
            learning_baseline=learner is not None and not learner.aborted,
            learning_aborted=learner.aborted if learner is not None else "",
            alerts_raised=self.tracker.raised + seq.stale_raised)
