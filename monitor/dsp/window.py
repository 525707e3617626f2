"""Rolling window of segment summaries, and the window's complex amplitudes.

Each incoming block is Kalman-filtered and cut into segments of at most 0.1 s;
a :class:`Segment` keeps the segment's demodulated phasor (6 complex), the
energy of the third difference of the filter residual (a white-noise measure
the 16 Hz signal cannot leak into: it is attenuated by (ω/fs)³ ≈ 1e-3) and its
sample count. :class:`Rolling` keeps the last
``window_s`` seconds of segments. :func:`amplitudes` turns a window into the
complex amplitudes Z at the running frequency, their noise variances and the
steadiness measures that tell start-up and run-down apart from steady running.

>>> r = Rolling(window_s=1.0)
>>> for i in range(15):
...     r.update(Segment(t=0.1 * i + 0.05, dt=0.1, n=100, phasor=np.ones(6, complex), noise2=np.zeros(6)))
>>> len(r), round(r.span, 2)
(10, 1.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .kalman import Resonator

__all__ = ["Segment", "Rolling", "WindowAmplitudes", "amplitudes", "referred_from_design"]

REL_FLOOR = 2e-5  # relative precision floor of a complex amplitude
ABS_FLOOR = 1e-12  # m or rad
MOTION_SHARE = 0.3  # a channel carries the motion when its mean amplitude is this share of the main channel's


@dataclass
class Segment:
    """A ≤0.1 s piece of one screen's filtered signal."""

    t: float  # mid time, s since the screen's reference time
    dt: float  # duration, s
    n: int  # samples
    phasor: np.ndarray  # (6,) mean of z·e^{-iψ}: complex amplitude at the design frequency
    noise2: np.ndarray  # (6,) sum of squared third differences of the filter residual


class Rolling:
    """The last ``window_s`` seconds of segments (by their own sample times), kept as arrays: a
    segment's fields are written into preallocated rows, the window is the live range of rows."""

    def __init__(self, window_s: float, capacity: int = 128):
        self.window_s = window_s
        capacity = max(capacity, 1)
        self._t, self._dt, self._n = np.empty(capacity), np.empty(capacity), np.empty(capacity, np.int64)
        self._ph: np.ndarray | None = None  # (capacity, channels) once the first segment came
        self._noise: np.ndarray | None = None
        self._a = self._b = 0  # the live rows: [a, b)

    def update(self, seg: Segment) -> None:
        if self._ph is None or self._noise is None or self._ph.shape[1] != len(seg.phasor):
            self._ph = np.empty((len(self._t), len(seg.phasor)), complex)
            self._noise = np.empty((len(self._t), len(seg.phasor)))
            self._a = self._b = 0
        if self._b == len(self._t):
            self._make_room()
        b = self._b
        self._t[b], self._dt[b], self._n[b], self._ph[b], self._noise[b] = seg.t, seg.dt, seg.n, seg.phasor, seg.noise2
        self._b = b = b + 1
        while self._a < b and self._t[b - 1] - self._t[self._a] >= self.window_s - 1e-9:
            self._a += 1

    def _make_room(self) -> None:
        """Move the live rows to the front (twice the room when they fill more than half)."""
        live, cap = self._b - self._a, len(self._t)
        size = cap * 2 if live > cap // 2 else cap
        for name in ("_t", "_dt", "_n", "_ph", "_noise"):
            old = getattr(self, name)
            new = np.empty((size,) + old.shape[1:], old.dtype)
            new[:live] = old[self._a:self._b]
            setattr(self, name, new)
        self._a, self._b = 0, live

    def clear(self) -> None:
        self._a = self._b = 0

    def __len__(self) -> int:
        return self._b - self._a

    @property
    def span(self) -> float:
        """Seconds covered, first segment's start to last one's end (segments of equal length)."""
        if self._b == self._a:
            return 0.0
        return float(self._t[self._b - 1] - self._t[self._a] + self._dt[self._b - 1])

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Times (k,), sample counts (k,), phasors (k, 6), noise energies (k, 6): read-only views, valid
        until the next :meth:`update` (copy to keep them)."""
        a, b = self._a, self._b
        if self._ph is None or self._noise is None:
            return np.empty(0), np.empty(0, np.int64), np.empty((0, 6), complex), np.empty((0, 6))
        views = self._t[a:b], self._n[a:b], self._ph[a:b], self._noise[a:b]
        for v in views:
            v.flags.writeable = False
        return views


@dataclass
class WindowAmplitudes:
    """What a window says about the screen's steady harmonic motion."""

    z: np.ndarray  # (6,) complex amplitudes at the running frequency, q = Re(Z e^{iωt}), m and rad
    var: np.ndarray  # (6,) noise variance E|δZ|²
    frequency_hz: float
    amplitude_spread: float  # (max − min)/mean of the segment amplitudes: the largest of the channels that carry
    # the motion (mean at least MOTION_SHARE of the main channel's)
    phase_rms: float  # rad: residual of the phase after a slow chirp (frequency not steady when large)
    samples: int


def amplitudes(rolling: Rolling, res: Resonator) -> WindowAmplitudes:
    """Complex amplitudes of the window at its running frequency (phase-slope estimate)."""
    t, n, ph, noise2 = rolling.arrays()
    main = int(np.argmax(np.abs(ph).sum(axis=0)))
    mag = np.abs(ph[:, main])
    phase = np.unwrap(np.angle(ph[:, main]))
    wts = n * mag**2
    if not np.sum(wts) > 0:  # no motion at all (e.g. six zero channels): weigh the segments alike
        wts = n.astype(float)
    if len(t) > 1:
        sw = wts.sum()
        tm, pm = wts @ t / sw, wts @ phase / sw
        dt, dp = t - tm, phase - pm
        wdt = wts * dt
        sdd = max(float(wdt @ dt), 1e-30)
        slope = float(wdt @ dp) / sdd  # rad/s
        rest = dp - slope * dt  # the phase less its straight line (weighted: orthogonal to 1 and dt)
        # every segment referred to the window's end through the main channel's own phase, so a
        # wandering speed smears no amplitude and no phase between channels
        derot = np.exp(-1j * (rest + slope * (t - t[-1])))
        # a wandering speed bends the phase: what a slow chirp does not explain is not steady running.
        # The weighted least-squares quadratic, by its one new direction: dt² less its own straight line
        dt2 = dt * dt
        q = dt2 - (wts @ dt2) / sw - (wdt @ dt2) / sdd * dt
        wq = wts * q
        qq = float(wq @ q)
        if qq > 1e-12 * float(wts @ (dt2 * dt2)):  # not when the window has fewer than 3 weighed times
            rest = rest - (float(wq @ rest) / qq) * q
        phase_rms = float(np.sqrt(wts @ rest**2 / sw))
    else:
        slope, phase_rms, derot = 0.0, 0.0, np.ones(len(t))
    z = np.sum(ph * (n * derot)[:, None], axis=0) / n.sum()
    omega = 2 * math.pi * res.f0_hz + slope
    z = z / res.response(omega / res.fs)  # the filter's exact gain at the running frequency
    sigma2 = noise2.sum(axis=0) / n.sum() / 20.0  # white noise: E[(Δ³n)²] = 20σ²
    # a floor for noise-free data: the model and the 7-digit encoding are exact to about 1e-5
    var = np.maximum(4.0 * sigma2 / n.sum(), (REL_FLOOR * np.abs(z)) ** 2 + ABS_FLOOR**2)
    return WindowAmplitudes(z, var, omega / (2 * math.pi), _spread(np.abs(ph), main), phase_rms, int(n.sum()))


def _spread(mags: np.ndarray, main: int) -> float:
    """(max − min)/mean of the segment amplitudes ``mags`` (segments, 6), the largest of the channels carrying
    the motion. Not the main channel's alone: a sensor of three whose Y axis flipped (which no rigid fit can
    see) left X as it was and Y at a third, and a window holding a second of it was judged healthy on a B
    screen at 65 %.

    >>> round(_spread(np.array([[4.0, 4.0, 0.1], [4.0, 4.0, 0.2], [4.0, 1.3, 0.1]]), 0), 3)
    0.871
    """
    means = mags.mean(axis=0)
    carry = means >= MOTION_SHARE * means[main]
    m = mags[:, carry]
    return float(np.max((m.max(axis=0) - m.min(axis=0)) / np.maximum(means[carry], 1e-30)))


def referred_from_design(amp: WindowAmplitudes, drive_hz: float) -> WindowAmplitudes:
    """Amplitudes of accelerations that were scaled to displacements at ``drive_hz`` (``−a/ω_d²``),
    referred to the running frequency: × (ω_d/ω)², variances × (ω_d/ω)⁴."""
    g = (drive_hz / amp.frequency_hz) ** 2 if amp.frequency_hz > 0 else 1.0
    return replace(amp, z=amp.z * g, var=amp.var * g * g)
