"""The per-block signal stage: Kalman smoothing, noise measure, demodulation into segments.

Per block (six channels, ``fs`` Hz): the steady-state Kalman resonator
(:class:`~monitor.dsp.kalman.Resonator`) smooths every channel into its
analytic form z = p + i·q; the third difference of the residual y − Re z
measures the white sensor noise (the 16 Hz signal cannot leak into it); z is
demodulated at the nominal drive frequency and cut into segments of
``segment_s``. After a (re)start the first ``WARMUP_PERIODS`` filter time
constants are dropped while the filter settles.

:meth:`Demodulator.update` takes one block or many consecutive blocks' samples
at once. Samples of a segment not yet complete are kept until it is; every
segment is then summed whole (all of a call's segments in one ``einsum`` for the
phasors and one for the noise) and demodulated from its own start phase, so the
segments do not depend on how the samples were split into calls: batched and
block by block give the same numbers, bit for bit.

>>> import numpy as np
>>> d = Demodulator(16.167, 1000.0, bandwidth_hz=1.0, segment_s=0.1)
>>> ends = d.update(np.zeros((6, 1000)))
>>> d.warmup_n, len(ends), ends[0].k_end, d.get()
(318, 6, 418, 1000)
>>> y = np.sin(2 * np.pi * 16.3 * np.arange(3000) / 1000.0) * np.arange(1.0, 7.0)[:, None]
>>> one, many = Demodulator(16.167, 1000.0, 1.0, 0.1), Demodulator(16.167, 1000.0, 1.0, 0.1)
>>> a = [e for k in range(0, 3000, 100) for e in one.update(y[:, k:k + 100])]   # block by block
>>> b = many.update(y[:, :1250]) + many.update(y[:, 1250:])                      # two batches
>>> len(b), all(p.k_end == q.k_end and (p.segment.phasor == q.segment.phasor).all() for p, q in zip(a, b))
(26, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .kalman import Resonator
from .window import Segment

__all__ = ["Demodulator", "SegmentEnd", "WARMUP_PERIODS"]

WARMUP_PERIODS = 2.0  # filter settling after a (re)start, in units of 1/(2π·bandwidth)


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
        self.carrier = np.exp(-1j * self.w0 * np.arange(self.seg_n))  # e^{-i·w0·k} through a segment
        self.reset()

    def reset(self) -> None:
        """Forget the filter and the open segment (start, gap, resync)."""
        self.kstate: np.ndarray | None = None
        self.resid_tail = np.zeros((6, 0))  # last filter residuals, for the third difference
        self.psi = 0.0  # demodulation phase at the open segment's first sample (0 at the reset), rad
        self.k = 0  # samples since the reference time
        self.since_reset = 0
        self.acc_start = 0  # sample where the open segment starts
        self.open_z, self.open_d3 = np.zeros((6, 0), complex), np.zeros((6, 0))  # its samples so far

    def get(self) -> int:
        """Samples processed since the last reset."""
        return self.k

    def update(self, y: np.ndarray) -> list[SegmentEnd]:
        """Process ``y`` (6, n), m and rad: one block, or many consecutive blocks' samples at once;
        returns the segments it completed, in order (the same however the samples are split)."""
        z, d3 = self._filter(y)
        i = self._settle(y.shape[1])
        self.k += y.shape[1] - i
        if i == y.shape[1]:
            return []
        z = np.concatenate([self.open_z, z[:, i:]], axis=1)
        d3 = np.concatenate([self.open_d3, d3[:, i:]], axis=1)
        whole = z.shape[1] // self.seg_n * self.seg_n
        self.open_z, self.open_d3 = z[:, whole:].copy(), d3[:, whole:].copy()
        return self._segments(z[:, :whole], d3[:, :whole])

    def _filter(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z = p + i·q, and the residual's third difference (zeros where the residual does not reach
        back three samples, just after a reset: in the warm-up anyway), each for y's samples."""
        z, self.kstate = self.res.run(y, self.kstate)
        n = y.shape[1]
        resid = np.concatenate([self.resid_tail, y - z.real], axis=1)
        d3 = resid[:, 3:] - resid[:, :-3] + 3.0 * (resid[:, 1:-2] - resid[:, 2:-1])  # third difference
        if d3.shape[1] < n:
            d3 = np.concatenate([np.zeros((y.shape[0], n - d3.shape[1])), d3], axis=1)
        self.resid_tail = resid[:, -3:]
        return z, d3

    def _settle(self, n: int) -> int:
        """Skip what is left of the warm-up in the next ``n`` samples (the filter settles); returns how many."""
        take = min(n, max(self.warmup_n - self.since_reset, 0))
        if take:
            self.since_reset += take
            self.k += take
            self.acc_start = self.k
            self.psi = (self.w0 * self.since_reset) % (2 * math.pi)  # in one step: however the samples came
        return take

    def _segments(self, z: np.ndarray, d3: np.ndarray) -> list[SegmentEnd]:
        """Whole segments of samples (6, m·seg_n): phasors and noise of all of them in one sum each,
        demodulated at the nominal drive frequency from each segment's own phase."""
        s, m = self.seg_n, z.shape[1] // self.seg_n
        d = d3.reshape(d3.shape[0], m, s)
        sums = np.einsum("cms,s->mc", z.reshape(z.shape[0], m, s), self.carrier)
        noise = np.einsum("cms,cms->mc", d, d)
        out = []
        for j in range(m):
            phasor = sums[j] * complex(math.cos(self.psi), -math.sin(self.psi)) / s
            seg = Segment((self.acc_start + s / 2) / self.fs, s / self.fs, s, phasor, noise[j])
            self.acc_start += s
            self.psi = (self.psi + self.w0 * s) % (2 * math.pi)
            out.append(SegmentEnd(self.acc_start, self.acc_start / self.fs, seg))
        return out
