"""The per-block signal stage: Kalman smoothing, noise measure, demodulation into segments.

Per block (six channels, ``fs`` Hz): the steady-state Kalman resonator
(:class:`~monitor.dsp.kalman.Resonator`) smooths every channel into its
analytic form z = p + i·q; the third difference of the residual y − Re z
measures the white sensor noise (the 16 Hz signal cannot leak into it); z is
demodulated at the nominal drive frequency and cut into segments of
``segment_s``. After a (re)start the first ``WARMUP_PERIODS`` filter time
constants are dropped while the filter settles.

>>> import numpy as np
>>> d = Demodulator(16.167, 1000.0, bandwidth_hz=1.0, segment_s=0.1)
>>> ends = d.update(np.zeros((6, 1000)))
>>> d.warmup_n, len(ends), ends[0].k_end, d.get()
(318, 6, 418, 1000)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .kalman import Resonator
from .window import Segment

__all__ = ["Demodulator", "SegmentEnd", "WARMUP_PERIODS", "CARRIER_CACHE"]

WARMUP_PERIODS = 2.0  # filter settling after a (re)start, in units of 1/(2π·bandwidth)
CARRIER_CACHE = 4  # block lengths whose carrier is kept (least recently used goes first)


@dataclass(frozen=True)
class SegmentEnd:
    """A finished segment and where it ends: ``k_end`` samples (``t_end`` s) after the reference time."""

    k_end: int
    t_end: float
    segment: Segment


@lru_cache(maxsize=16)
def _resonator(drive_hz: float, fs: float, bandwidth_hz: float) -> Resonator:
    """One filter design per (drive, rate, bandwidth), shared by the screens (it is never changed):
    a new screen costs no Riccati solution (1.3 ms)."""
    return Resonator(drive_hz, fs, bandwidth_hz)


class Demodulator:
    """Kalman resonator, residual noise and demodulation of one screen at sampling rate ``fs`` (Hz)."""

    def __init__(self, drive_hz: float, fs: float, bandwidth_hz: float, segment_s: float):
        self.fs = fs
        self.res = _resonator(drive_hz, fs, bandwidth_hz)
        self.w0 = 2 * math.pi * drive_hz / fs  # rad/sample
        self.seg_n = max(1, int(round(segment_s * fs)))
        self.warmup_n = int(WARMUP_PERIODS / (2 * math.pi * bandwidth_hz) * fs)
        self._carriers: dict[int, np.ndarray] = {}
        self.reset()

    def reset(self) -> None:
        """Forget the filter and the open segment (start, gap, resync)."""
        self.kstate: np.ndarray | None = None
        self.resid_tail = np.zeros((6, 0))  # last filter residuals, for the third difference
        self.psi = 0.0  # demodulation phase at the next sample, rad
        self.k = 0  # samples since the reference time
        self.since_reset = 0
        self.acc_n, self.acc_ph, self.acc_in = 0, np.zeros(6, complex), np.zeros(6)
        self.acc_start = 0

    def get(self) -> int:
        """Samples processed since the last reset."""
        return self.k

    def carrier(self, n: int) -> np.ndarray:
        """e^{-i·w0·k} for k = 0..n-1 (cached for the last ``CARRIER_CACHE`` block lengths)."""
        c = self._carriers.pop(n, None)
        if c is None:
            c = np.exp(-1j * self.w0 * np.arange(n))
            while len(self._carriers) >= CARRIER_CACHE:
                del self._carriers[next(iter(self._carriers))]  # the least recently used
        self._carriers[n] = c  # (re)inserted last: the most recently used
        return c

    def update(self, y: np.ndarray) -> list[SegmentEnd]:
        """Process one block ``y`` (6, n), m and rad; returns the segments it completed, in order."""
        z, self.kstate = self.res.run(y, self.kstate)
        n = y.shape[1]
        resid = np.concatenate([self.resid_tail, y - z.real], axis=1)
        d3 = resid[:, 3:] - resid[:, :-3] + 3.0 * (resid[:, 1:-2] - resid[:, 2:-1])  # third difference
        lag = n - d3.shape[1]  # > 0 just after a reset: those samples are in the warm-up anyway
        self.resid_tail = resid[:, -3:]
        rot = np.exp(-1j * self.psi) * self.carrier(n)  # demodulation at the nominal drive frequency
        self.psi = (self.psi + self.w0 * n) % (2 * math.pi)
        out: list[SegmentEnd] = []
        i = 0
        while i < n:
            if self.since_reset < self.warmup_n:  # let the filter settle before anything is kept
                take = min(n - i, self.warmup_n - self.since_reset)
                self.since_reset += take
                self.k += take
                i += take
                self.acc_start = self.k
                continue
            take = min(n - i, self.seg_n - self.acc_n)
            self._accumulate(z[:, i : i + take] @ rot[i : i + take], d3[:, max(i - lag, 0) : i + take - lag], take)
            i += take
            if self.acc_n == self.seg_n:
                out.append(self._close_segment())
        return out

    def _accumulate(self, phasor_sum: np.ndarray, d: np.ndarray, take: int) -> None:
        self.acc_ph = self.acc_ph + phasor_sum
        self.acc_in = self.acc_in + np.einsum("ij,ij->i", d, d)
        self.acc_n += take
        self.k += take

    def _close_segment(self) -> SegmentEnd:
        mid = (self.acc_start + self.seg_n / 2) / self.fs
        seg = Segment(mid, self.seg_n / self.fs, self.seg_n, self.acc_ph / self.seg_n, self.acc_in)
        self.acc_n, self.acc_ph, self.acc_in, self.acc_start = 0, np.zeros(6, complex), np.zeros(6), self.k
        return SegmentEnd(self.k, self.k / self.fs, seg)
