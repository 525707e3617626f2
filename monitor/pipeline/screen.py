"""One screen's stages in order: sequencer → demodulator → hop clock → diagnoser → features, summary, alerts, baseline.

Per block the :class:`~monitor.pipeline.sequencer.Sequencer` admits it (or
raises), the :class:`~monitor.dsp.demod.Demodulator` turns it into segments
(a run of consecutive blocks with nothing between them in one call);
per segment the :class:`~monitor.pipeline.hop.HopClock` says whether a hop is
due; per hop the :class:`~monitor.pipeline.diagnoser.Diagnoser` judges the
window, :func:`~monitor.pipeline.features.build_features` describes it, the
summary policy and the alert state machine take it, and commissioning (if under
way) keeps the window; when it has enough, the screen's learned baseline takes over.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections import deque
from collections.abc import Callable, Sequence
from itertools import accumulate

import numpy as np

from ..diagnosis.alerts import SpringFaultTracker
from ..diagnosis.baseline import Baseline
from ..diagnosis.commissioning import Commissioning
from ..diagnosis.estimator import FitRequest, ModelEstimator
from ..dsp.demod import Demodulator
from ..dsp.window import WindowAmplitudes, amplitudes, referred_from_design
from ..errors import InvalidBlock
from ..records import AccelBlock, Alert, Block, CentroidBlock, Features, Output
from .accel import AccelFrontEnd, Fronted
from .config import MonitorConfig
from .diagnoser import Diagnoser, Diagnosis
from .features import blind_features, build_features
from .hop import HopClock
from .judging import PendingHop, judge_hops
from .learning import learn
from .sequencer import Admission, Sequencer
from .snapshot import ScreenSnapshot
from .summary import SummaryPolicy

__all__ = ["ScreenPipeline"]

OnBaseline = Callable[[str, Baseline], None]


class ScreenPipeline:
    """The stages of one screen; :meth:`update` takes its valid blocks in order (:meth:`update_many`:
    many at once, the same outputs)."""

    def __init__(self, screen_id: str, fs: float, cfg: MonitorConfig, estimator: ModelEstimator,
                 baseline: Baseline, learner: Commissioning | None, on_baseline: OnBaseline | None = None,
                 model_baseline: Baseline | None = None):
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
        self.estimator, self.model_baseline = estimator, model_baseline or baseline
        self.t_ref: float | None = None  # UNIX time of sample k = 0
        self.latest: Features | None = None
        self.active: dict[str, Alert] = {}  # by kind (sensor_fault: by kind and sensor)
        self.front: AccelFrontEnd | None = None  # an accelerometer screen's fusion
        self.fused: CentroidBlock | None = None  # the last AccelBlock, fused
        self._blind_next = -math.inf  # when the next unknown hop of a blind accelerometer screen is due
        self.pending: deque[PendingHop] = deque()  # hops due, not yet judged (update_many's defer)

    def _demodulator(self, fs: float) -> Demodulator:
        ps = self.cfg.pipeline
        return Demodulator(self.cfg.screen.drive_hz, fs, ps.kalman_bandwidth_hz, ps.segment_s)

    def reset_signal(self) -> None:
        """Forget the filter, the window and the warm start (start, gap, resync, new rate)."""
        self.demod.reset()
        self.hops.reset()
        self.diagnoser.reset()

    def update(self, block: Block) -> list[Output]:
        """Process one valid block of this screen; raises ``InvalidBlock`` for a misplaced one."""
        (got,) = self.update_many([block])
        if isinstance(got, InvalidBlock):
            raise got
        return got

    def update_many(self, blocks: Sequence[Block], defer: bool = False) -> list[list[Output] | InvalidBlock]:
        """Process this screen's blocks in order: per block its outputs, or the ``InvalidBlock`` that
        refused it (it changed nothing), exactly as :meth:`update` block by block would.

        The sequencer admits each block in turn; consecutive CentroidBlocks with no alert, restart or
        new rate between them are demodulated in one call. An AccelBlock is analysed on its own.
        With ``defer``, the hops of the last run of CentroidBlocks are left :attr:`pending` (their
        outputs join the block lists returned when :func:`judge_hops` judges them).
        """
        results: list[list[Output] | InvalidBlock] = []
        run: list[tuple[list[Output], CentroidBlock]] = []  # admitted, not yet demodulated
        for block in blocks:
            try:
                adm = self._admit(block)
            except InvalidBlock as exc:
                results.append(exc)
                continue
            if isinstance(block, AccelBlock) or adm.alerts or adm.restart or adm.new_rate:
                self._demodulate(run)
            out = self._start(block, adm)
            results.append(out)
            if isinstance(block, AccelBlock):
                out += self._accel(block, adm.new_rate or adm.restart, out)
            else:
                run.append((out, block))
        self._demodulate(run)
        if not defer:
            judge_hops(self.estimator, [self])
        return results

    def _admit(self, block: Block) -> Admission:
        """The sequencer's word on the next block (raises ``InvalidBlock``; then nothing changed)."""
        if isinstance(block, AccelBlock) and self.front is not None:
            self.front.admit(block.names, block.positions)  # too many names, or one moved: refused
        elif self.sequencer.blocks and (isinstance(block, AccelBlock) or self.front is not None):
            raise InvalidBlock("mixed_input", f"{self.screen_id} sends {'AccelBlocks' if self.front else 'CentroidBlocks'}"
                                              "; one screen has one kind of input")
        return self.sequencer.update(block)

    def _start(self, block: Block, adm: Admission) -> list[Output]:
        """Act on an admission (new filter, restart); returns its alerts, the block's first outputs."""
        if adm.new_rate or adm.restart:
            judge_hops(self.estimator, [self])  # against the fits they were due with
        if adm.new_rate:
            self.demod = self._demodulator(block.fs)
        if adm.new_rate or adm.restart:
            self.reset_signal()
        return [*self._track(adm.alerts)]

    def _accel(self, block: AccelBlock, restart: bool, out: list[Output]) -> list[Output]:
        """An AccelBlock's fusion, with the blocks held in doubt before it, through the signal stages."""
        got = self._fuse(block, restart, out)
        if got.blind:
            return self._blind(block.t_end, got.blind)
        if got.blocks:
            self._signal(got.blocks[0].t0, [b.data for b in got.blocks], [out] * len(got.blocks))
            judge_hops(self.estimator, [self])
        return []

    def _demodulate(self, run: list[tuple[list[Output], CentroidBlock]]) -> None:
        """Demodulate a run of admitted CentroidBlocks in one call; each one's outputs join its list."""
        if run:
            self._signal(run[0][1].t0, [b.data for _, b in run], [o for o, _ in run])
            run.clear()

    def _signal(self, t0: float, data: list[np.ndarray], outs: list[list[Output]]) -> None:
        """Consecutive blocks' samples (the first starting at UNIX ``t0``) through demodulator and hop clock:
        each hop due is left :attr:`pending`, its outputs for the list in ``outs`` of the block that completed
        its segment."""
        if self.demod.k == 0:
            self.t_ref = t0
        t_ref = t0 if self.t_ref is None else self.t_ref
        ends_at = list(accumulate((d.shape[1] for d in data), initial=self.demod.k))[1:]  # per block: no numpy
        for end in self.demod.update(data[0] if len(data) == 1 else np.concatenate(data, axis=1)):
            if self.hops.update(end):
                amp = amplitudes(self.hops.rolling, self.demod.res)
                if self.front is not None:  # fused displacements are exact at the design frequency
                    amp = referred_from_design(amp, self.cfg.screen.drive_hz)
                self.pending.append(PendingHop(outs[bisect_left(ends_at, end.k_end)], t_ref + end.t_end, amp))

    def _fuse(self, block: AccelBlock, restart: bool, out: list[Output]) -> Fronted:
        """What the front end made of the block; sensor alerts go to ``out``."""
        if self.front is None:
            self.front = AccelFrontEnd(self.screen_id, block.fs, self.cfg)
        elif restart:
            self.front.restart(block.fs)
        got = self.front.update(block)
        out += self._track(got.alerts)
        self.fused = got.fused
        if got.restart or got.blind:  # what the window holds was seen with that sensor
            self.reset_signal()
        return got

    def _blind(self, time: float, why: str) -> list[Output]:
        """An unknown hop every ``hop_s`` (``why``) while the good sensors cannot observe the six motions,
        or are in doubt."""
        if time < self._blind_next:
            return []
        self._blind_next = time + self.cfg.pipeline.hop_s
        assert self.front is not None
        f = self.latest = blind_features(self.screen_id, time, why, self.baseline,
                                         self.front.status(), self.front.ratios)
        self.summary.update(f)
        return [f]

    def mark_stale(self) -> list[Alert]:
        return self._track(self.sequencer.mark_stale())

    def _track(self, alerts: list[Alert]) -> list[Alert]:
        """Keep the active alert of each kind; returns ``alerts``."""
        for a in alerts:
            if a.active:
                self.active[a.slot] = a
            else:
                self.active.pop(a.slot, None)
        return alerts

    def hop_request(self) -> FitRequest | Diagnosis:
        """The fit the oldest pending hop's window needs (or its verdict: not fitted; ``AccelFrontEnd.covariance``)."""
        amp, cal = self.pending[0].amp, self.baseline.calibration
        return self.diagnoser.request(amp, cal, self.front.covariance(amp.z) if self.front and cal is None else None)

    def hop_judged(self, diag: Diagnosis) -> None:
        """The oldest pending hop, judged: its features and alerts join its block's outputs."""
        hop = self.pending.popleft()
        time, amp = hop.time, hop.amp
        progress = self.learner.progress() if self.learner is not None else ""
        sensors = (self.front.status(), self.front.ratios) if self.front is not None else ({}, {})
        f = self.latest = build_features(self.screen_id, time, amp, diag, self.baseline, progress, *sensors)
        self.summary.update(f)
        dec = diag.decision
        alerts = self._track(self.tracker.update(time, dec.state, dec.location, dec.health,
                                                 self.tracker.fitted(f.group_health)))
        self._learn(time, amp, diag)
        hop.out += [f, *alerts]

    def _learn(self, time: float, amp: WindowAmplitudes, diag: Diagnosis) -> None:
        learned = None if self.learner is None else learn(self.learner, self.estimator, self.screen_id, time, amp, diag)
        if learned is None:
            return
        self.baseline, self.learner = learned, None
        self.diagnoser.reset()  # the next window is judged against the screen's own motion
        if self.on_baseline is not None:
            self.on_baseline(self.screen_id, learned)

    def recommission(self) -> None:
        """Forget the learned baseline and commission afresh (after a spring replacement)."""
        ps = self.cfg.pipeline
        self.baseline, self.learner = self.model_baseline, Commissioning(ps.commissioning_s, ps.hop_s)
        self.diagnoser.reset()

    def snapshot(self) -> ScreenSnapshot:
        seq, learner = self.sequencer, self.learner
        t_last = None if self.t_ref is None else self.t_ref + self.demod.k / self.demod.fs
        return ScreenSnapshot(
            screen_id=self.screen_id, fs=seq.fs, blocks=seq.blocks, samples=seq.samples, gaps=seq.gaps,
            rejected=dict(seq.rejected), stale=seq.stale, t_first=seq.t_first, t_last=t_last,
            latest=self.latest, active_alerts=tuple(self.active.values()), baseline=self.baseline,
            learning_baseline=learner is not None and not learner.refused,
            learning_aborted=learner.refused if learner is not None else "",
            alerts_raised=self.tracker.raised + seq.stale_raised + (self.front.raised if self.front else 0),
            tolerance=self.front.allowance.state() if self.front else "")
