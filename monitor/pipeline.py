"""The pipeline: CentroidBlocks in, feature objects and alerts out. No I/O.

One :class:`Pipeline` serves many screens; each gets its own state on first
sight. Per block: sequencing checks, steady-state Kalman smoothing of the six
channels (:mod:`monitor.kalman`), demodulation into ≤0.1 s segments, the rolling
window (:mod:`monitor.window`). Per hop (``hop_s`` of sample time): the
window's complex amplitudes, the paper's features and estimate, the model-based
estimate (:mod:`monitor.estimator`), the decision and the alerts. Analysis time
is always the samples' own time, so the daemon (fed from Zenoh) and replay (fed
from MCAP) produce the same outputs from the same blocks.

>>> from monitor.simulator import simulate
>>> from monitor.scenario import Scenario
>>> p = Pipeline()
>>> out = [o for b in simulate(p.model, Scenario(duration_s=14, fault_group="B", fault_health=0.6))
...        for o in p.update(b)]
>>> f = [o for o in out if isinstance(o, Features)][-1]
>>> f.state, f.location, round(f.health, 1)
('faulty', 'B', 0.6)
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from dataclasses import asdict, dataclass

import numpy as np

from .alerts import SpringFaultTracker
from .baseline import Baseline, BaselineLearner, BaselineStore
from .config import MonitorConfig
from .contract import Alert, CentroidBlock, InvalidBlock, parse_block
from .decision import Decision, decide, steady_reason, unknown
from .estimator import ModelEstimator
from .kalman import Resonator
from .model import CHANNELS, GROUPS, ScreenModel, ellipse_slope
from .paper_method import eq13, locate
from .window import Rolling, Segment, amplitudes

log = logging.getLogger("monitor.pipeline")
WARMUP_PERIODS = 2.0  # filter settling after a (re)start, in units of 1/(2π·bandwidth)
SUMMARY_HOPS = 30  # the summary averages the last this-many judged hops of the same verdict
RESYNC_BLOCKS = 20  # this many blocks in a row from before accepted data: the sensor clock was reset
MAX_SCREENS = 2000  # screens one pipeline keeps state for; more are refused


@dataclass
class Features:
    """One analysis hop of one screen (published on ``<prefix>/<id>/features``)."""

    screen_id: str
    time: float  # UNIX s, end of the window
    state: str  # healthy | faulty | unknown
    reason: str  # why unknown
    frequency_hz: float | None
    pp: dict  # peak-to-peak of the six channels at the running frequency, m and rad
    phasor: dict  # complex amplitudes [re, im]: q(t) = Re(Z e^{iωt}), t from the window's end
    delta_theta_z_pp: float | None  # rad, θz_pp minus the healthy baseline
    slope_theta_x_theta_z: float | None  # long-axis slopes, θz on the horizontal axis
    slope_theta_y_theta_z: float | None
    location: str | None
    side: str | None
    health: float | None  # model-based estimate
    health_sigma: float | None
    health_paper: float | None  # Eq. 13 (clipped to 0..1)
    location_paper: str | None  # the paper's sign rules
    mass_factor: float | None  # material mass, × nominal m2 (the fit's nuisance parameter)
    mass_factor_sigma: float | None
    force_scale: float | None  # exciting force, × nominal
    force_scale_sigma: float | None
    evidence: float | None  # Δχ² of the fault hypothesis over healthy, this window
    location_margin: float | None  # Δχ² of the runner-up group over the chosen one, recent windows
    noise_rms: dict  # per-sample noise estimate of the six channels, m and rad
    baseline: str  # model | learned

    def to_dict(self) -> dict:
        return asdict(self)


class ScreenState:
    """Everything the pipeline keeps for one screen."""

    def __init__(self, screen_id: str, fs: float, cfg: MonitorConfig, baseline: Baseline,
                 learner: BaselineLearner | None):
        self.screen_id, self.cfg = screen_id, cfg
        self.rolling = Rolling(cfg.pipeline.window_s)
        self.tracker = SpringFaultTracker(screen_id, cfg.alerts)
        self.baseline, self.learner = baseline, learner
        self.t_ref: float | None = None  # UNIX time of sample k = 0
        self.t_first: float | None = None  # UNIX time of the first sample ever accepted
        self.last_seq: int | None = None
        self.expected_t0 = 0.0
        self.stale = False
        self.blocks = self.samples = self.gaps = self.stale_raised = 0
        self.behind = 0  # consecutive blocks timed before data already accepted
        self.rejected: Counter[str] = Counter()
        self.latest: Features | None = None
        self.history: deque[Features] = deque(maxlen=SUMMARY_HOPS)
        self.active: dict[str, Alert] = {}
        self.set_rate(fs)

    def set_rate(self, fs: float) -> None:
        """(Re)build the filter for sampling rate ``fs`` (Hz) and start the signal afresh."""
        ps = self.cfg.pipeline
        self.fs = fs
        self.res = Resonator(self.cfg.screen.drive_hz, fs, ps.kalman_bandwidth_hz)
        self.w0 = 2 * math.pi * self.cfg.screen.drive_hz / fs  # rad/sample
        self.seg_n = max(1, int(round(ps.segment_s * fs)))
        self.warmup_n = int(WARMUP_PERIODS / (2 * math.pi * ps.kalman_bandwidth_hz) * fs)
        self._carriers: dict[int, np.ndarray] = {}
        self.reset_signal()

    def carrier(self, n: int) -> np.ndarray:
        """e^{-i·w0·k} for k = 0..n-1 (cached per block length)."""
        c = self._carriers.get(n)
        if c is None:
            c = self._carriers[n] = np.exp(-1j * self.w0 * np.arange(n))
        return c

    @property
    def t_last(self) -> float | None:
        """UNIX time just after the last sample processed."""
        return None if self.t_ref is None else self.t_ref + self.k / self.fs

    @property
    def alerts_raised(self) -> int:
        return self.tracker.raised + self.stale_raised

    def reset_signal(self) -> None:
        """Forget the filter and the window (start, gap, sampling-rate change)."""
        self.kstate = None
        self.resid_tail = np.zeros((6, 0))  # last filter residuals, for the third difference
        self.psi = 0.0  # demodulation phase at the next sample, rad
        self.k = 0  # samples since t_ref
        self.since_reset = 0
        self.acc_n, self.acc_ph, self.acc_in = 0, np.zeros(6, complex), np.zeros(6)
        self.acc_start = 0
        self.rolling.clear()
        self.next_hop: float | None = None
        self.estimate = None  # the last window's model fit (a warm start for the next)
        # per-group χ² of recent windows: their sum locates a fault that one window leaves open
        self.trail: deque[list[float]] = deque(maxlen=max(3, int(3 * self.cfg.pipeline.window_s
                                                                 / self.cfg.pipeline.hop_s)))


class Pipeline:
    """Feed blocks with :meth:`update` (or payloads with :meth:`feed`); read the outputs."""

    def __init__(self, config: MonitorConfig | None = None, model: ScreenModel | None = None,
                 baselines: BaselineStore | None = None):
        self.cfg = config or MonitorConfig()
        self.model = model or ScreenModel(self.cfg.screen)
        self.estimator = ModelEstimator(self.model)
        self.store = baselines
        self.model_baseline = Baseline("model", 2 * abs(self.model.harmonic()[5]))
        self.screens: dict[str, ScreenState] = {}
        self.rejected: Counter[str] = Counter()

    # --- input --------------------------------------------------------------
    def feed(self, payload: bytes, key_screen: str | None = None) -> tuple[CentroidBlock | None, list]:
        """Parse and process one payload: (the accepted block or None, outputs).

        An invalid payload is counted and logged, never raised; it changes nothing.
        """
        try:
            block = parse_block(payload)
            if key_screen is not None and block.screen_id != key_screen:
                raise InvalidBlock("id_mismatch", f"payload says {block.screen_id!r}, key says {key_screen!r}")
            return block, self.update(block)
        except InvalidBlock as exc:
            self.reject(exc.reason, str(exc), key_screen)
            return None, []

    def reject(self, reason: str, detail: str, screen_id: str | None = None) -> None:
        self.rejected[reason] += 1
        if screen_id in self.screens:
            self.screens[screen_id].rejected[reason] += 1
        n = self.rejected[reason]
        if n <= 10 or n % 1000 == 0:
            log.warning("rejected block%s (%s, %d so far): %s",
                        f" for {screen_id}" if screen_id else "", reason, n, detail)

    def update(self, block: CentroidBlock) -> list:
        """Process one valid block; raises :class:`InvalidBlock` for out-of-order or repeated ones."""
        st = self.screens.get(block.screen_id)
        if st is None:
            if len(self.screens) >= MAX_SCREENS:
                raise InvalidBlock("too_many_screens", f"already {MAX_SCREENS} screens; {block.screen_id!r} refused")
            st = self.screens[block.screen_id] = self._new_screen(block.screen_id, block.fs)
        out: list = []
        tol = 0.5 / block.fs
        if st.last_seq is not None and block.t0 < st.expected_t0 - tol:
            if block.seq == st.last_seq:
                raise InvalidBlock("repeated_seq", f"seq {block.seq} at t0 {block.t0:.3f} was accepted already")
            st.behind += 1
            if st.behind < RESYNC_BLOCKS:
                raise InvalidBlock("out_of_order", f"seq {block.seq} at t0 {block.t0:.3f} overlaps data already "
                                                   "accepted")
            # the sensor's clock went back (or one block carried a bogus future time): start over
            log.warning("%s: %d blocks in a row before t0 %.3f; restarting its timeline", st.screen_id,
                        st.behind, st.expected_t0)
            st.reset_signal()
            st.last_seq = None
        st.behind = 0
        if st.last_seq is not None:
            if block.fs != st.fs:
                log.info("%s: sampling rate %g -> %g Hz, restarting its analysis", st.screen_id, st.fs, block.fs)
                st.set_rate(block.fs)
            elif block.t0 > st.expected_t0 + tol:
                out += self._gap(st, block.t0)
        if st.stale:
            out += self._stale_clear(st, block.t0)
        if st.k == 0:
            st.t_ref = block.t0
        if st.t_first is None:
            st.t_first = block.t0
        st.last_seq, st.expected_t0 = block.seq, block.t_end
        st.blocks += 1
        st.samples += block.n
        out += self._process(st, block.data)
        return out

    def _new_screen(self, screen_id: str, fs: float) -> ScreenState:
        baseline, learner = self.model_baseline, None
        if self.cfg.pipeline.baseline == "learn":
            stored = self.store.load(screen_id) if self.store else None
            if stored is not None:
                baseline = stored
                log.info("%s: learned baseline loaded (theta_z_pp %.4e rad)", screen_id, stored.theta_z_pp)
            else:
                learner = BaselineLearner(self.cfg.pipeline.commissioning_s, self.cfg.pipeline.hop_s)
        return ScreenState(screen_id, fs, self.cfg, baseline, learner)

    # --- staleness ----------------------------------------------------------
    def mark_stale(self, screen_id: str) -> list[Alert]:
        """The sensor has been silent for ``stale_after_s`` (the daemon's wall clock says so)."""
        st = self.screens.get(screen_id)
        if st is None or st.stale:
            return []
        return [self._stale_raise(st, st.expected_t0 + self.cfg.alerts.stale_after_s)]

    def _gap(self, st: ScreenState, t0: float) -> list:
        out = []
        if not st.stale and t0 - st.expected_t0 >= self.cfg.alerts.stale_after_s:
            out.append(self._stale_raise(st, st.expected_t0 + self.cfg.alerts.stale_after_s))
        st.gaps += 1
        st.reset_signal()
        return out

    def _stale_raise(self, st: ScreenState, time: float) -> Alert:
        st.stale = True
        silent = time - st.expected_t0
        a = Alert(st.screen_id, time, "sensor_stale", "warning", True, None, None, None,
                  f"no data from the sensor for {silent:.0f} s")
        st.active["sensor_stale"] = a
        st.stale_raised += 1
        return a

    def _stale_clear(self, st: ScreenState, time: float) -> list[Alert]:
        st.stale = False
        st.active.pop("sensor_stale", None)
        return [Alert(st.screen_id, time, "sensor_stale", "warning", False, None, None, None,
                      "sensor data resumed")]

    # --- signal processing --------------------------------------------------
    def _process(self, st: ScreenState, y: np.ndarray) -> list:
        out: list = []
        z, st.kstate = st.res.run(y, st.kstate)
        n = y.shape[1]
        resid = np.concatenate([st.resid_tail, y - z.real], axis=1)
        d3 = resid[:, 3:] - resid[:, :-3] + 3.0 * (resid[:, 1:-2] - resid[:, 2:-1])  # third difference
        lag = n - d3.shape[1]  # > 0 just after a reset: those samples are in the warm-up anyway
        st.resid_tail = resid[:, -3:]
        rot = np.exp(-1j * st.psi) * st.carrier(n)  # demodulation at the nominal drive frequency
        st.psi = (st.psi + st.w0 * n) % (2 * math.pi)
        i = 0
        while i < n:
            if st.since_reset < st.warmup_n:  # let the filter settle before anything is kept
                take = min(n - i, st.warmup_n - st.since_reset)
                st.since_reset += take
                st.k += take
                i += take
                st.acc_start = st.k
                continue
            take = min(n - i, st.seg_n - st.acc_n)
            st.acc_ph = st.acc_ph + z[:, i : i + take] @ rot[i : i + take]
            d = d3[:, max(i - lag, 0) : i + take - lag]
            st.acc_in = st.acc_in + np.einsum("ij,ij->i", d, d)
            st.acc_n += take
            st.k += take
            i += take
            if st.acc_n == st.seg_n:
                mid = (st.acc_start + st.seg_n / 2) / st.fs
                st.rolling.update(Segment(mid, st.seg_n / st.fs, st.seg_n, st.acc_ph / st.seg_n, st.acc_in))
                st.acc_n, st.acc_ph, st.acc_in, st.acc_start = 0, np.zeros(6, complex), np.zeros(6), st.k
                out += self._maybe_hop(st)
        return out

    def _maybe_hop(self, st: ScreenState) -> list:
        ps = self.cfg.pipeline
        t_end = st.k / st.fs
        if st.rolling.span < ps.window_s - 1e-6:
            return []
        if st.next_hop is None:
            st.next_hop = t_end
        if t_end < st.next_hop - 1e-6:
            return []
        while st.next_hop <= t_end + 1e-6:
            st.next_hop += ps.hop_s
        return self._hop(st, st.t_last)

    def _hop(self, st: ScreenState, time: float) -> list:
        amp = amplitudes(st.rolling, st.res)
        z = amp.z
        pp = 2 * np.abs(z)
        est, margin, why = None, None, steady_reason(amp, self.cfg.screen.drive_hz, self.cfg.decision)
        if why:
            dec: Decision = unknown(why)
        else:
            est = st.estimate = self.estimator.fit(z, amp.var, 2 * math.pi * amp.frequency_hz, st.estimate)
            st.trail.append([f.chi2 for f in est.groups])
            summed = np.sum(st.trail, axis=0)
            order = np.argsort(summed)
            margin = float(summed[order[1]] - summed[order[0]])
            dec = decide(est, self.cfg.decision, GROUPS[int(order[0])])
        best = est.groups[GROUPS.index(dec.location or est.group)] if est else None
        slope_x, slope_y = ellipse_slope(z[5], z[3]), ellipse_slope(z[5], z[4])
        d_tz = float(pp[5] - st.baseline.theta_z_pp)
        loc_p = health_p = None
        if dec.state != "unknown":
            loc_p, side_p = locate(d_tz, slope_x)
            health_p = min(max(eq13(pp[0], pp[1], pp[2], side_p), 0.0), 1.0)
        f = Features(
            screen_id=st.screen_id, time=time, state=dec.state, reason=dec.reason,
            frequency_hz=amp.frequency_hz, pp={c: float(v) for c, v in zip(CHANNELS, pp)},
            phasor={c: [float(v.real), float(v.imag)] for c, v in zip(CHANNELS, z)},
            delta_theta_z_pp=d_tz, slope_theta_x_theta_z=slope_x, slope_theta_y_theta_z=slope_y,
            location=dec.location, side=dec.side, health=_opt(dec.health),
            health_sigma=_opt(best.sigma if dec.state == "faulty" else None),
            health_paper=_opt(health_p), location_paper=loc_p,
            mass_factor=_opt(best.mass_factor if best else None),
            mass_factor_sigma=_opt(best.mass_sigma if best else None),
            force_scale=_opt(best.force_scale if best else None),
            force_scale_sigma=_opt(best.force_sigma if best else None),
            evidence=_opt(est.evidence if est else None), location_margin=_opt(margin),
            noise_rms={c: float(v) for c, v in zip(CHANNELS, np.sqrt(amp.var * amp.samples / 4))},
            baseline=st.baseline.source)
        st.latest = f
        if f.state != "unknown":
            st.history.append(f)
        out: list = [f]
        for a in st.tracker.update(time, dec.state, dec.location, dec.health):
            if a.active:
                st.active["spring_fault"] = a
            else:
                st.active.pop("spring_fault", None)
            out.append(a)
        if st.learner is not None:
            learned = st.learner.update(time, dec.state, float(pp[5]))
            if learned is not None:
                st.baseline, st.learner = learned, None
                log.info("%s: baseline learned from %.0f s (theta_z_pp %.4e rad)", st.screen_id,
                         learned.learned_from_s, learned.theta_z_pp)
                if self.store is not None:
                    self.store.save(st.screen_id, learned)
        return out

    # --- reading ------------------------------------------------------------
    def summary(self, screen_id: str) -> dict:
        """The replay summary of one screen (contract: ``type`` = ``summary``)."""
        st = self.screens[screen_id]
        base = {"type": "summary", "screen_id": screen_id, "state": "unknown", "location": None,
                "side": None, "health": None, "health_paper": None, "alerts": st.alerts_raised,
                "location_paper": None}
        if not st.history:
            return base
        last = st.history[-1]
        # trailing hops of the same verdict whose health agrees with the latest (a growing fault
        # keeps only the recent ones)
        tol = max(3 * (last.health_sigma or 0.0), 0.01)
        same = []
        for f in reversed(st.history):
            if f.state != last.state or f.location != last.location or abs(f.health - last.health) > tol:
                break
            same.append(f)
        hp = [f.health_paper for f in same if f.health_paper is not None]
        votes = Counter(f.location_paper for f in same if f.location_paper)
        base.update(state=last.state, location=last.location, side=last.side,
                    health=round(float(np.mean([f.health for f in same])), 4),
                    health_paper=round(float(np.mean(hp)), 4) if hp else None,
                    location_paper=votes.most_common(1)[0][0] if votes else None)
        return base

    def status(self, screen_id: str) -> dict:
        """Latest state of one screen (answers ``<prefix>/<id>/status``)."""
        st = self.screens[screen_id]
        return {"screen_id": screen_id, "summary": self.summary(screen_id),
                "latest": st.latest.to_dict() if st.latest else None,
                "active_alerts": [a.to_dict() for a in st.active.values()],
                "blocks": st.blocks, "samples": st.samples, "gaps": st.gaps, "rejected": dict(st.rejected),
                "stale": st.stale, "baseline": asdict(st.baseline),
                "learning_baseline": st.learner is not None and not st.learner.aborted}


def _opt(v) -> float | None:
    """A JSON-safe number: None for missing or non-finite (no Infinity in the payloads)."""
    return None if v is None or not math.isfinite(v) else float(v)
