"""Sequencing of one screen's blocks: order, gaps, resync, sampling-rate changes, staleness.

A block that overlaps data already accepted is refused (``repeated_seq``,
``out_of_order``) and changes nothing, except that ``RESYNC_BLOCKS`` of them in
a row mean the sensor's clock went back (or one block carried a bogus future
time): the timeline starts over. A gap restarts the signal; a gap of
``stale_after_s`` or more raises ``sensor_stale`` first, and the next block
clears it (never timed before its raise), unless the monitor lost the blocks itself (``excused``, by
the next block's t0: a full queue, or the screen shed). A new sampling rate restarts the analysis.

A gateway that stamps blocks by its own clock, or reports a measured rate, is not a gap or a new rate:
a block whose ``seq`` follows the last one's continues the signal if it starts within ``JITTER_S`` (at
most a quarter of the block) of where the last one ended, other blocks within half a sample; a rate
within ``RATE_TOLERANCE`` of the one in use is that rate (the signal's time stays the first block's t0
plus its samples counted at that rate).

>>> import numpy as np
>>> from monitor.records import CentroidBlock
>>> s = Sequencer("s1", 1000.0, stale_after_s=5.0)
>>> s.update(CentroidBlock("s1", 0, 100.0, 1000.0, np.zeros((6, 100)))).restart
False
>>> a = s.update(CentroidBlock("s1", 1, 110.0, 1000.0, np.zeros((6, 100))))
>>> a.restart, [(x.kind, x.active) for x in a.alerts], s.get().gaps
(True, [('sensor_stale', True), ('sensor_stale', False)], 1)
>>> s.excused.update({130.0, 150.0})  # the daemon lost the blocks before these itself
>>> a = s.update(CentroidBlock("s1", 9, 130.0, 1000.0, np.zeros((6, 100))))
>>> a.restart, a.alerts, s.get().gaps, s.excused
(True, [], 2, {150.0})
>>> [(x.kind, x.active) for x in s.update(CentroidBlock("s1", 11, 140.0, 1000.0, np.zeros((6, 100)))).alerts]
[('sensor_stale', True), ('sensor_stale', False)]
>>> a = s.update(CentroidBlock("s1", 12, 140.1 - 0.004, 1000.002, np.zeros((6, 100))))  # 4 ms early, 2 ppm off
>>> a.restart, a.new_rate, s.fs
(False, False, 1000.0)
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field

from ..constants import AlertKind, Level
from ..errors import InvalidBlock
from ..records import Alert, Block

__all__ = ["Sequencer", "Admission", "SequenceCounts", "RESYNC_BLOCKS", "JITTER_S", "RATE_TOLERANCE"]

log = logging.getLogger("monitor.pipeline")
RESYNC_BLOCKS = 20  # this many blocks in a row from before accepted data: the sensor clock was reset
JITTER_S = 0.02  # s: how far the block after the last (by seq) may start from where that one ended
RATE_TOLERANCE = 1e-4  # relative: a sampling rate this close to the one in use is that rate (a crystal's 100 ppm)


@dataclass
class Admission:
    """What accepting a block means for the rest of the pipeline."""

    alerts: list[Alert] = field(default_factory=list)  # sensor_stale raised and/or cleared
    restart: bool = False  # the signal starts afresh (gap, resync)
    new_rate: bool = False  # the sampling rate changed: rebuild the filter and start afresh


@dataclass(frozen=True)
class SequenceCounts:
    blocks: int
    samples: int
    gaps: int
    stale: bool
    stale_raised: int
    t_first: float | None  # UNIX s of the first sample ever accepted
    fs: float  # Hz


class Sequencer:
    """Admits the blocks of one screen, or raises :class:`~monitor.errors.InvalidBlock`."""

    def __init__(self, screen_id: str, fs: float, stale_after_s: float):
        self.screen_id, self.fs, self.stale_after_s = screen_id, fs, stale_after_s
        self.last_seq: int | None = None
        self.expected_t0 = 0.0  # UNIX s where the next block should start
        self.stale = False
        self.stale_time = 0.0  # UNIX s of the last sensor_stale raise
        self.blocks = self.samples = self.gaps = self.stale_raised = 0
        self.behind = 0  # consecutive blocks timed before data already accepted
        self.excused: set[float] = set()  # t0 of blocks whose gap before is the monitor's doing (dropped, shed)
        self.t_first: float | None = None
        self.rejected: Counter[str] = Counter()

    def reset(self) -> None:
        """Start the timeline over: the next block is accepted whatever its time."""
        self.last_seq = None

    def get(self) -> SequenceCounts:
        return SequenceCounts(self.blocks, self.samples, self.gaps, self.stale, self.stale_raised,
                              self.t_first, self.fs)

    def update(self, block: Block) -> Admission:
        """Admit one block; raises ``InvalidBlock`` for a repeated or out-of-order one."""
        adm = Admission()
        tol = self._tolerance(block)
        if self.last_seq is not None and block.t0 < self.expected_t0 - tol:
            self._behind(block)
            adm.restart = True
        self.behind = 0
        if self.last_seq is not None:
            if abs(block.fs - self.fs) > RATE_TOLERANCE * self.fs:
                log.info("%s: sampling rate %g -> %g Hz, restarting its analysis", self.screen_id, self.fs, block.fs)
                self.fs, adm.new_rate = block.fs, True
            elif block.t0 > self.expected_t0 + tol:
                adm.alerts += self._gap(block.t0, block.t0 in self.excused)
                adm.restart = True
        if self.excused:  # each was for one block's gap only
            self.excused = {t for t in self.excused if t > block.t0}
        if self.stale:
            adm.alerts.append(self._stale_clear(block.t0))
        if self.t_first is None:
            self.t_first = block.t0
        self.last_seq, self.expected_t0 = block.seq, block.t_end
        self.blocks += 1
        self.samples += block.n
        return adm

    def _tolerance(self, block: Block) -> float:
        """s: how far from where the last block ended this one may start and still continue it."""
        half = 0.5 / block.fs
        if self.last_seq is None or block.seq != self.last_seq + 1:
            return half
        return max(half, min(JITTER_S, 0.25 * block.n / block.fs))

    def _behind(self, block: Block) -> None:
        if block.seq == self.last_seq:
            raise InvalidBlock("repeated_seq", f"seq {block.seq} at t0 {block.t0:.3f} was accepted already")
        self.behind += 1
        if self.behind < RESYNC_BLOCKS:
            raise InvalidBlock("out_of_order", f"seq {block.seq} at t0 {block.t0:.3f} overlaps data already "
                                               "accepted")
        # the sensor's clock went back (or one block carried a bogus future time): start over
        log.warning("%s: %d blocks in a row before t0 %.3f; restarting its timeline", self.screen_id,
                    self.behind, self.expected_t0)
        self.reset()

    def mark_stale(self) -> list[Alert]:
        """The sensor has been silent for ``stale_after_s`` (a wall clock says so)."""
        if self.stale:
            return []
        return [self._stale_raise(self.expected_t0 + self.stale_after_s)]

    def _gap(self, t0: float, excused: bool) -> list[Alert]:
        out = []
        if not self.stale and not excused and t0 - self.expected_t0 >= self.stale_after_s:
            out.append(self._stale_raise(self.expected_t0 + self.stale_after_s))
        self.gaps += 1
        return out

    def _stale_raise(self, time: float) -> Alert:
        self.stale, self.stale_time = True, time
        silent = time - self.expected_t0
        self.stale_raised += 1
        return Alert(self.screen_id, time, AlertKind.SENSOR_STALE, Level.WARNING, True, None, None, None,
                     f"no data from the sensor for {silent:.0f} s")

    def _stale_clear(self, time: float) -> Alert:
        self.stale = False
        return Alert(self.screen_id, max(time, self.stale_time), AlertKind.SENSOR_STALE, Level.WARNING, False, None, None, None,
                     "sensor data resumed")
