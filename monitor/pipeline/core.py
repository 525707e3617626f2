"""The pipeline: CentroidBlocks or AccelBlocks in, feature objects and alerts out. No I/O.

One :class:`Pipeline` serves many screens; each gets its own
:class:`~monitor.pipeline.screen.ScreenPipeline` on first sight. Per block:
sequencing checks, steady-state Kalman smoothing of the six channels,
demodulation into ≤0.1 s segments, the rolling window. Per hop (``hop_s`` of
sample time): the window's complex amplitudes, the paper's features and
estimate, the model-based estimate, the decision and the alerts. Analysis time
is always the samples' own time, so the daemon (fed from Zenoh) and replay (fed
from MCAP) produce the same outputs from the same blocks. Parsing payloads is
:func:`monitor.io.feed`'s; learned baselines are kept by a
:class:`~monitor.pipeline.stage.BaselineStore` the caller gives.

>>> from monitor.physics.simulator import simulate
>>> from monitor.physics.scenario import Scenario
>>> p = Pipeline()
>>> out = [o for b in simulate(p.model, Scenario(duration_s=14, fault_group="B", fault_health=0.6))
...        for o in p.update(b)]
>>> f = [o for o in out if isinstance(o, Features)][-1]
>>> f.state, f.location, round(f.health, 1)
('faulty', 'B', 0.6)
>>> p.snapshot("s1").blocks
140
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from functools import partial
from typing import Any

from ..constants import BaselineSource
from ..diagnosis.baseline import Baseline
from ..diagnosis.commissioning import Commissioning
from ..diagnosis.estimator import ModelEstimator
from ..errors import InvalidBlock
from ..physics.model import ScreenModel
from ..records import Alert, Block, CentroidBlock, Features, Output  # noqa: F401 (Features: the doctest)
from .config import MonitorConfig
from .judging import guarded, judge_hops
from .screen import ScreenPipeline
from .snapshot import ScreenSnapshot
from .stage import BaselineStore

__all__ = ["Pipeline", "MAX_SCREENS"]

log = logging.getLogger("monitor.pipeline")
MAX_SCREENS = 2000  # screens one pipeline keeps state for; new ids beyond are refused (counted)


class Pipeline:
    """Feed valid blocks with :meth:`update`; read :meth:`snapshot`, :meth:`summary`, :meth:`status`.

    ``config``: the settings (default: built-in); ``model``: the screen model (default: from
    ``config.screen``); ``baselines``: where learned baselines are loaded from and saved to
    (with ``baseline = "learn"``; none: learned afresh each run, never saved).
    """

    def __init__(self, config: MonitorConfig | None = None, model: ScreenModel | None = None,
                 baselines: BaselineStore | None = None):
        self.cfg = config or MonitorConfig()
        self.model = model or ScreenModel(self.cfg.screen)
        self.estimator = ModelEstimator(self.model)
        self.store = baselines
        self.model_baseline = Baseline(BaselineSource.MODEL, 2 * abs(self.model.harmonic()[5]))
        self._screens: dict[str, ScreenPipeline] = {}
        self._commission_on_sight: set[str] = set()  # recommissioned before they were seen
        self._excused_unseen: dict[str, set[float]] = {}  # excuse_gap before the screen started (one batch)
        self.rejected: Counter[str] = Counter()  # refused blocks by reason, all screens
        self.evicted = 0  # screens forgotten by :meth:`evict`

    @property
    def screen_ids(self) -> tuple[str, ...]:
        """The screens seen so far, in order of first sight."""
        return tuple(self._screens)

    def __contains__(self, screen_id: object) -> bool:
        return screen_id in self._screens

    def update(self, block: Block) -> list[Output]:
        """Process one valid block; raises :class:`~monitor.errors.InvalidBlock` for out-of-order or
        repeated ones (they change nothing)."""
        return self._screen(block).update(block)

    def update_many(self, blocks: Sequence[Block], isolate: bool = False) -> list[list[Output] | InvalidBlock]:
        """Process blocks (of any screens) in order: per block its outputs, or the ``InvalidBlock`` that
        refused it (the caller counts it with :meth:`reject`), exactly as :meth:`update` one block at a
        time would; each screen's consecutive blocks are analysed together
        (:meth:`ScreenPipeline.update_many <monitor.pipeline.screen.ScreenPipeline.update_many>`), and the
        screens' hops are fitted together (:func:`~monitor.pipeline.judging.judge_hops`). With ``isolate`` (a
        daemon), a screen whose analysis raises (a bug) has each of its blocks here refused as ``internal_error``
        (logged), and the other screens' results are unchanged; without, the exception goes on."""
        results: list[list[Output] | InvalidBlock] = []
        runs: dict[str, list[int]] = {}
        for i, block in enumerate(blocks):
            try:
                self._screen(block)  # screens start in order of first sight, up to MAX_SCREENS
            except InvalidBlock as exc:
                results.append(exc)
                continue
            results.append([])
            runs.setdefault(block.screen_id, []).append(i)
        failed: set[str] = set()
        for sid, at in runs.items():
            st = self._screens[sid]
            step = partial(st.update_many, [blocks[i] for i in at], defer=True)
            for i, got in zip(at, guarded(st, step, isolate, failed) or []):
                results[i] = got
        failed |= judge_hops(self.estimator, [self._screens[sid] for sid in runs if sid not in failed], isolate)
        for sid in failed:  # what of its blocks was done is unknown: each refused, as one block's bug was
            for i in runs[sid]:
                if not isinstance(results[i], InvalidBlock):  # a refusal stands (an out-of-order block is recorded)
                    results[i] = InvalidBlock("internal_error", f"the analysis of {sid}'s blocks failed (logged)")
        return results

    def _screen(self, block: Block) -> ScreenPipeline:
        """The block's screen, started on first sight (``InvalidBlock``: too many screens)."""
        st = self._screens.get(block.screen_id)
        if st is None:
            if len(self._screens) >= MAX_SCREENS:
                raise InvalidBlock("too_many_screens", f"already {MAX_SCREENS} screens; {block.screen_id!r} refused")
            st = self._screens[block.screen_id] = self._new_screen(block.screen_id, block.fs)
            st.sequencer.excused |= self._excused_unseen.pop(block.screen_id, set())  # its blocks before came in its batch
        return st

    def fused(self, screen_id: str) -> CentroidBlock | None:
        """The centroid motion the last block of an accelerometer screen was fused into (m, rad at the
        design frequency; None: a CentroidBlock screen, or the good sensors cannot observe six motions)."""
        st = self._screens.get(screen_id)
        return None if st is None else st.fused

    def reject(self, reason: str, detail: str, screen_id: str | None = None) -> None:
        """Count (and log, sparingly) a refused block."""
        self.rejected[reason] += 1
        if screen_id is not None and screen_id in self._screens:
            self._screens[screen_id].sequencer.rejected[reason] += 1
        n = self.rejected[reason]
        if n <= 10 or n % 1000 == 0:
            log.warning("rejected block%s (%s, %d so far): %s",
                        f" for {screen_id}" if screen_id else "", reason, n, detail)

    def evict(self, screen_id: str) -> bool:
        """Forget an (idle) screen and free its slot; its next block starts it afresh. False: unknown id.

        A learned baseline already saved stays in the store and is loaded again.
        """
        if self._screens.pop(screen_id, None) is None:
            return False
        self.evicted += 1
        log.info("%s: evicted (idle); %d screens kept", screen_id, len(self._screens))
        return True

    def adopt(self, other: "Pipeline") -> None:
        """Take over ``other``'s screens and refusal counts (a share of the same replay, run elsewhere:
        no screen in both)."""
        self._screens.update(other._screens)
        self.rejected.update(other.rejected)
        self.evicted += other.evicted

    def excuse_gap(self, screen_id: str, t0: float) -> None:
        """The monitor itself lost blocks of this screen before its block at ``t0`` (a full queue, or
        shed): the gap before that block restarts the analysis as any gap does, but is no ``sensor_stale``.
        Of a screen not started yet, kept for when its first block starts it (in the same ingest batch)."""
        st = self._screens.get(screen_id)
        if st is None and len(self._excused_unseen) >= MAX_SCREENS:
            self._excused_unseen.clear()  # screens refused, never started
        excused = st.sequencer.excused if st is not None else self._excused_unseen.setdefault(screen_id, set())
        if len(excused) < 1000:
            excused.add(t0)

    def mark_stale(self, screen_id: str) -> list[Alert]:
        """The sensor has been silent for ``stale_after_s`` (the daemon's wall clock says so)."""
        st = self._screens.get(screen_id)
        return [] if st is None else st.mark_stale()

    def _new_screen(self, screen_id: str, fs: float) -> ScreenPipeline:
        baseline, learner = self.model_baseline, None
        if screen_id in self._commission_on_sight:
            self._commission_on_sight.discard(screen_id)
            learner = Commissioning(self.cfg.pipeline.commissioning_s, self.cfg.pipeline.hop_s)
        elif self.cfg.pipeline.baseline == "learn":
            try:
                stored = self.store.load(screen_id) if self.store else None
            except OSError as exc:  # not its content: the file cannot be read now (EMFILE, EIO, EACCES)
                raise InvalidBlock("baseline_unavailable", f"{screen_id}'s learned baseline cannot be read "
                                   f"({type(exc).__name__}: {exc}); its blocks are refused until it can") from exc
            if stored is not None:
                baseline = stored
                log.info("%s: learned baseline loaded (theta_z_pp %.4e rad)", screen_id, stored.theta_z_pp)
            else:
                learner = Commissioning(self.cfg.pipeline.commissioning_s, self.cfg.pipeline.hop_s)
        save = self.store.save if self.store is not None else None
        return ScreenPipeline(screen_id, fs, self.cfg, self.estimator, baseline, learner, save, self.model_baseline)

    def recommission(self, screen_id: str) -> bool:
        """Commission ``screen_id`` afresh (after a spring replacement); False if it was not seen yet
        (it then commissions from its first block).

        Until commissioning ends the screen is diagnosed against the model; what the
        store holds is the caller's to keep or archive.
        """
        st = self._screens.get(screen_id)
        if st is None:
            self._commission_on_sight.add(screen_id)
            return False
        st.recommission()
        log.info("%s: commissioning restarted", screen_id)
        return True

    def commissioning(self, screen_id: str) -> bool:
        """Whether ``screen_id`` is commissioning now, or will from its first block (neither refused nor done)."""
        st = self._screens.get(screen_id)
        if st is None:
            return screen_id in self._commission_on_sight
        return st.learner is not None and not st.learner.refused

    # --- reading ------------------------------------------------------------
    def snapshot(self, screen_id: str) -> ScreenSnapshot:
        """A frozen copy of one screen's counters and latest results (KeyError: never seen)."""
        return self._screens[screen_id].snapshot()

    def summary(self, screen_id: str) -> dict[str, Any]:
        """The replay summary of one screen (contract: ``type`` = ``summary``)."""
        st = self._screens[screen_id]
        return st.summary.summary(st.snapshot().alerts_raised, st.tracker.held_group)

    def status(self, screen_id: str) -> dict[str, Any]:
        """Latest state of one screen (answers ``<prefix>/<id>/status``)."""
        s = self.snapshot(screen_id)
        return {"screen_id": screen_id, "summary": self.summary(screen_id),
                "latest": s.latest.to_dict() if s.latest else None,
                "active_alerts": [a.to_dict() for a in s.active_alerts],
                "blocks": s.blocks, "samples": s.samples, "gaps": s.gaps, "rejected": dict(s.rejected),
                "stale": s.stale, "baseline": s.baseline.to_dict(), "learning_baseline": s.learning_baseline,
                "sensitivity_tolerance": s.tolerance or None}

