"""The accelerometer front end of one screen: AccelBlocks in, fused CentroidBlocks and sensor alerts out.

Per block: :class:`~monitor.dsp.fusion.Fusion` corrects and high-passes every
sensor and predicts each from the others; the
:class:`~monitor.diagnosis.sensor_check.SensorJudge` updates the good set; the
good sensors are fused into the six centroid motions (displacements at the
design frequency), which go on through the pipeline like a CentroidBlock. A
sensor left out raises ``sensor_fault`` (``location``: its name; level
``warning``), taken back it clears; when the good sensors no longer observe all
six motions every active sensor fault goes to ``alarm`` and the screen is
``unknown`` with that reason. A block whose good sensors fit one rigid motion
worse than they usually do (:meth:`~monitor.diagnosis.sensor_usual.Usual.doubt`)
is held, not analysed, so that a sensor going wrong spoils no verdict before
the check has told which it is: the held blocks go on to the analysis with the
first block that fits as usual again (a knock, a rock striking near a sensor,
spoils a block or two), are dropped when the check leaves a sensor out, and
after ``HOLD_VERDICTS`` verdicts of doubt with no sensor left out the screen is
``unknown`` with the doubt as its reason until a block fits again.
"""

from __future__ import annotations

from itertools import combinations

import logging

import numpy as np

from ..constants import AlertKind, Level
from ..diagnosis.sensor_check import FORGET_S, FORGOTTEN, NO_DATA, Change, Evidence, SensorJudge
from ..diagnosis.sensor_clipping import pinned
from ..dsp.fusion import Cleaned, Disagreement, Fusion
from ..errors import InvalidBlock
from ..records import AccelBlock, Alert, CentroidBlock
from .allowance import SPAN_VERDICTS, Allowance
from .config import MonitorConfig
from .sequencer import RESYNC_BLOCKS

__all__ = ["AccelFrontEnd", "Fronted"]

log = logging.getLogger("monitor.pipeline")

MAX_KNOWN = 32  # sensor names one screen keeps at once: the contract's 16 and as many renamed ones not yet forgotten
HOLD_VERDICTS = 4  # verdicts' worth of blocks in doubt held (the check names a sensor in three, after its onset's)
RESURVEY_BLOCKS = RESYNC_BLOCKS  # this many blocks in a row with the same moved positions: the sensors were re-surveyed


class Fronted:
    """What one AccelBlock gave: the fused blocks to analyse now, in order (this one and those held
    before it; none while it is held), alerts, why the screen cannot be analysed ("" when it can:
    the good sensors cannot observe 6 DOF, or a doubt held too long), whether the analysis restarts
    (a sensor left out for disagreeing: without what it spoilt; held blocks dropped), and the fused
    block to record (None: cannot observe 6 DOF)."""

    __slots__ = ("blocks", "alerts", "blind", "restart", "fused")

    def __init__(self, blocks: list[CentroidBlock], alerts: list[Alert], blind: str, restart: bool,
                 fused: CentroidBlock | None = None):
        self.blocks, self.alerts, self.blind, self.restart, self.fused = blocks, alerts, blind, restart, fused


class AccelFrontEnd:
    """Fusion and the sensor check of one screen at sampling rate ``fs`` (Hz)."""

    def __init__(self, screen_id: str, fs: float, cfg: MonitorConfig):
        self.screen_id, self.cfg = screen_id, cfg
        self.mountings = cfg.mountings_of(screen_id)
        self.fusion = Fusion(fs, cfg.screen.drive_hz, cfg.sensors.highpass_hz)
        self.judge = SensorJudge(cfg.sensors, fs)
        self.active: dict[str, Alert] = {}  # sensor name -> its active sensor_fault
        self.blind = ""  # why the good sensors cannot observe the six motions ("" when they can)
        self.raised = 0  # sensor_fault alerts raised (not counting level changes and clears)
        self._names: set[str] = set()  # the last block's sensors
        self._back: dict[str, float] = {}  # sensors back in the blocks within the high-pass's settling: since when
        self._held: list[CentroidBlock] = []  # blocks in doubt, held back from the analysis
        self._doubted = False  # in doubt for longer than the blocks held: the screen is unknown meanwhile
        self.allowance = Allowance(cfg.sensors.sensitivity_tolerance, SPAN_VERDICTS * cfg.sensors.judge_s, self.mountings)
        self._move_key: tuple[tuple[str, ...], bytes] | None = None  # the last refused block's moved layout
        self._moves = 0  # blocks in a row with it

    def restart(self, fs: float) -> None:
        """A gap, resync or new rate: filters start afresh; verdicts stand."""
        if fs != self.judge.fs:
            self.fusion = Fusion(fs, self.cfg.screen.drive_hz, self.cfg.sensors.highpass_hz)
            self.judge.fs = fs
        self.fusion.reset()
        self.judge.reset()
        self._names = set()  # every filter starts afresh: each sensor settles again
        self._held, self._doubted = [], False  # the analysis restarts too
        self.allowance.reset()

    def admit(self, names: tuple[str, ...], positions: np.ndarray) -> None:
        """Refuse (``InvalidBlock``, nothing changed) a block that would bring this screen past
        ``MAX_KNOWN`` sensor names (a unit renaming its sensors block after block), or that moves a
        sensor (the contract: the same positions from block to block; a sensor forgotten after
        ``FORGET_S`` out of the blocks, or a screen forgotten, may come back elsewhere), unless
        ``RESURVEY_BLOCKS`` blocks in a row bring the same moved layout: re-surveyed, taken (logged)."""
        if moved := self.fusion.moved(names, positions):
            key = (names, positions.tobytes())
            self._moves = self._moves + 1 if key == self._move_key else 1
            self._move_key = key
            if self._moves < RESURVEY_BLOCKS:
                raise InvalidBlock("bad_position", f"{self.screen_id}: sensor {moved} m: a sensor's position is the "
                                                   f"same from block to block (taken as re-surveyed after "
                                                   f"{RESURVEY_BLOCKS} such blocks in a row)")
            log.warning("%s: sensor %s m in %d blocks in a row: taken as re-surveyed", self.screen_id, moved,
                        self._moves)
        self._move_key, self._moves = None, 0
        known = self.known | set(names)
        if len(known) > MAX_KNOWN:
            raise InvalidBlock("bad_sensors", f"{self.screen_id}: {len(known)} sensor names within {FORGET_S:g} s, "
                                              f"at most {MAX_KNOWN} (the same set from block to block)")

    def update(self, b: AccelBlock) -> Fronted:
        cleaned = self.fusion.clean(b.names, b.positions, b.data, self.mountings)
        ev = self._evidence(cleaned, dict(zip(b.names, pinned(b.data).tolist())))
        changes = self.judge.update(b.names, ev, b.n)
        if any(c.reason == FORGOTTEN for c in changes):
            self.fusion.keep(self.known)  # a forgotten sensor leaves nothing behind
        disp = self.fusion.fuse(cleaned.readings, self.judge.good)
        fused = None if disp is None else CentroidBlock(b.screen_id, b.seq, b.t0, b.fs, disp)
        settling = self._settling(b)
        self.allowance.observe(self.fusion, self.judge.good, b.t0, b.t_end, cleaned.rigid,
                               not settling & self.judge.good and self._moving(ev, b.n))
        doubt = self._doubt(ev, b.n) if fused is not None and not changes and not settling & self.judge.good else ""
        # a sensor left out for disagreeing spoilt the window; a change of the good set, the blocks held
        restart = any(not c.good and c.reason != NO_DATA for c in changes) or bool(changes and self._held)
        blind = self._blind_reason(b.names) if fused is None else ""
        if restart or blind:
            self._held, self._doubted = [], False
        ready, doubted = ([], "") if fused is None else self._hold(fused, doubt)
        alerts = [self._alert(b.t_end, c) for c in changes if c.good]
        if bool(blind) != bool(self.blind):
            alerts += self._relevel(b.t_end, Level.ALARM if blind else Level.WARNING, blind)
        self.blind = blind  # a sensor left out while the screen cannot be diagnosed is raised at alarm
        alerts += [self._alert(b.t_end, c) for c in changes if not c.good]
        return Fronted(ready, alerts, blind or doubted, restart, fused)

    def _hold(self, fused: CentroidBlock, doubt: str) -> tuple[list[CentroidBlock], str]:
        """The blocks to analyse now and, after too long in doubt, why none can be (see the module's doc)."""
        if not doubt:
            ready, self._held, self._doubted = [*self._held, fused], [], False
            return ready, ""
        if not self._doubted:
            self._held.append(fused)
            self._doubted = fused.t_end - self._held[0].t0 > HOLD_VERDICTS * self.cfg.sensors.judge_s  # contiguous
        if self._doubted:
            self._held = []
            return [], f"{doubt}: not diagnosed until the sensor check tells which sensor is wrong"
        return [], ""

    def _settling(self, b: AccelBlock) -> set[str]:
        """The sensors back in the blocks (after a gap in theirs, or a restart) for less than the high-pass's
        settling, 1 / ``highpass_hz`` s: their filters start afresh, so they are held in no doubt."""
        self._back.update((k, b.t0) for k in set(b.names) - self._names)
        self._names, settle = set(b.names), 1.0 / self.cfg.sensors.highpass_hz
        self._back = {k: t for k, t in self._back.items() if b.t0 - t < settle}
        return set(self._back)

    def _doubt(self, ev: Evidence, n: int) -> str:
        """Why this block of ``n`` samples' good sensors fit one rigid motion worse than usual ("" when they do
        not, or hardly move in the band judged: below ``min_motion``, as the check judges nothing). A screen
        stopped after running fitted to 85 % (noise), and read "not diagnosed until the sensor check tells
        which sensor is wrong" for as long as it stood."""
        if ev.full is None or not self._moving(ev, n):
            return ""
        return self.judge.usual.doubt(ev.full.ratio, {k: d.ratio for k, d in ev.predicted.items() if k in self.judge.good})

    def _moving(self, ev: Evidence, n: int) -> bool:
        """Whether the good sensors of this block of ``n`` samples move in the band judged (``min_motion``)."""
        good = self.judge.good & set(ev.predicted)
        return ev.full is not None and ev.full.own >= self.cfg.sensors.min_motion ** 2 * n * max(len(good), 1)

    def _evidence(self, cleaned: Cleaned, at_rail: dict[str, int]) -> Evidence:
        """The block's evidence on the sensors: how far they are from one rigid motion in the rigid band
        (:data:`~monitor.dsp.fusion.RIGID_BAND`), and what each reads over the whole band."""
        clean, f = cleaned.rigid, self.fusion
        good = self.judge.good & set(clean)
        full = f.residual(clean, good)
        without = {k: d for k in good if (d := f.residual(clean, good - {k})) is not None}
        ref = good if full is not None else set(clean)  # too few good ones: each is judged by all the others
        predicted = {k: d for k in clean if (d := f.prediction(clean, k, ref - {k})) is not None}
        rocking = {k: r for k in without if (r := f.rocking(clean, good - {k})) is not None}
        level = {k: float(np.sum(x**2)) for k, x in cleaned.readings.items()}
        everyone = full if len(good) == len(clean) else f.residual(clean, set(clean))  # all good: the same fit
        return Evidence(full, without, predicted, rocking, level, cleaned.dc,
                        self._pairs(clean, good, full, without), everyone, cleaned.hf, at_rail)

    def _pairs(self, clean: dict[str, np.ndarray], good: set[str], full: Disagreement | None,
               without: dict[str, Disagreement]) -> dict[tuple[str, str], Disagreement]:
        """The fit without each pair of good sensors, only when no one sensor's absence explains a misfit
        and four or more would be left (so that the pair can be told from the rest)."""
        s = self.cfg.sensors
        if len(good) < 6 or full is None or full.ratio <= s.max_disagreement or \
                min((d.ratio for d in without.values()), default=0.0) <= s.agree_again:
            return {}
        pairs = combinations(sorted(good), 2)
        return {k: d for k in pairs if (d := self.fusion.residual(clean, good - set(k))) is not None}

    @property
    def known(self) -> set[str]:
        """Every sensor name this screen keeps state for: good, or left out and not yet forgotten."""
        return self.judge.good | set(self.judge.bad)

    def covariance(self, z: np.ndarray) -> np.ndarray | None:
        """(6, 6): the error ``[sensors] sensitivity_tolerance`` makes in the window's fused motion ``z`` (6,)
        complex, or None: the plain fit (:mod:`~monitor.pipeline.allowance`). Asked only until the screen is
        commissioned: commissioning learns the motion as these sensors see it, their errors in it."""
        return self.allowance.covariance(self.fusion, self.judge.good, z)

    @property
    def ratios(self) -> dict[str, float]:
        """Each sensor's last disagreement with the others (relative RMS)."""
        return self.judge.ratios

    def status(self) -> dict[str, str]:
        """Each sensor seen: ``ok`` or why it is left out."""
        return {**{n: "ok" for n in sorted(self.judge.good)}, **self.judge.bad}

    def _blind_reason(self, names: tuple[str, ...]) -> str:
        good = sorted(n for n in names if n in self.judge.good)
        return (f"sensors: {', '.join(good) or 'none'} left of {len(names)}; the six motions need three good "
                "sensors not on one line")

    def _alert(self, time: float, c: Change) -> Alert:
        if c.good:
            self.active.pop(c.name, None)
            why = c.reason or "agrees with the others again: back in the fusion"
            return Alert(self.screen_id, time, AlertKind.SENSOR_FAULT, Level.WARNING, False, c.name, None, None,
                         f"sensor {c.name} {why}")
        self.raised += 1
        level = Level.ALARM if self.blind else Level.WARNING
        why = f"; {self.blind}: the screen cannot be diagnosed" if self.blind else ""
        a = self.active[c.name] = Alert(self.screen_id, time, AlertKind.SENSOR_FAULT, level, True, c.name,
                                        None, None, f"sensor {c.name} {c.reason}: left out of the fusion{why}")
        return a

    def _relevel(self, time: float, level: Level, blind: str) -> list[Alert]:
        out = []
        for name, a in self.active.items():
            why = f"; {blind}: the screen cannot be diagnosed" if blind else "; the others observe all six motions"
            self.active[name] = Alert(self.screen_id, time, a.kind, level, True, name, None, None,
                                      a.message.split(";")[0] + why)
            out.append(self.active[name])
        return out
