"""Kalman smoothing of a near-sinusoidal signal, designed with filterpy, run in bulk.

State model (per channel): a rotating phasor (p, q) with p the signal, and an offset c,
x_k = blockdiag(R(ω₀/fs), 1)·x_{k−1} + w, y_k = p_k + c_k + v, with white process noise w that
lets amplitude, phase and frequency wander, and the offset follow a slow drift (a displacement
sensor's static position, the box's sag under its load). z = p + i·q then tracks the signal's
analytic form A·e^{i(ωt+φ)}, with no part of a constant offset: the filter's gain from y to z is
zero at 0 Hz, run as y's first difference (exact), and :meth:`Resonator.run` starts, after a reset,
as if the first sample had always been there, so an offset leaves no transient either.

The filter is time-invariant, so its gain converges; the steady-state filter
x_k = (I − K H) F x_{k−1} + K y_k is a linear recursion, run with
``scipy.signal.lfilter`` over whole blocks and all channels at once (the
per-step filterpy loop costs ~50 µs a sample; this costs nanoseconds). The
process noise is chosen for a requested −3 dB half-bandwidth around ω₀, wide
enough to follow a few percent of speed drift; the filter's exact complex
response :meth:`Resonator.response` at the running frequency is divided out
when the phasor is read, so a drift costs no amplitude bias.

>>> r = Resonator(16.167, 1000.0, bandwidth_hz=1.0)
>>> round(abs(r.response(2 * np.pi * 16.167 / 1000.0)), 9)   # unit gain on the analytic signal
1.0
>>> round(abs(r.response(2 * np.pi * 17.167 / 1000.0)), 3)    # -3 dB, 1 Hz above
0.707
>>> z, _ = r.run(np.full((1, 2000), 0.02), None)              # a constant offset, 20 mm: nothing of it
>>> float(np.max(np.abs(z))) < 1e-12
True
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import solve_discrete_are
from scipy.optimize import brentq
from scipy.signal import lfilter

__all__ = ["Resonator", "design", "steady_state", "analytic_gain", "transfer", "OFFSET_Q"]


OFFSET_Q = 1.0  # the offset's process noise, as a share of the phasor's: a step in it is gone within a second


def design(f0_hz: float, fs: float, q: float) -> KalmanFilter:
    """The filterpy filter of the rotating phasor and an offset (R = 1, Q = q·diag(1, 1, OFFSET_Q))."""
    kf = KalmanFilter(dim_x=3, dim_z=1)
    th = 2 * math.pi * f0_hz / fs
    kf.F = np.array([[math.cos(th), -math.sin(th), 0.0], [math.sin(th), math.cos(th), 0.0], [0.0, 0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0, 1.0]])
    kf.R = np.array([[1.0]])
    kf.Q = q * np.diag([1.0, 1.0, OFFSET_Q])
    kf.P = np.eye(3)
    return kf


def steady_state(kf: KalmanFilter) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state gain K (3, 1) and prior covariance P (3, 3) from the discrete Riccati equation."""
    p = solve_discrete_are(kf.F.T, kf.H.T, kf.Q, kf.R)
    k = p @ kf.H.T @ np.linalg.inv(kf.H @ p @ kf.H.T + kf.R)
    return k, p


def transfer(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """lfilter's (numerator, denominator) in z⁻¹ of y → c·x for x_k = a x_{k−1} + b y_k: by the matrix
    determinant lemma, c·adj(zI − a)·b = det(zI − a + b c) − det(zI − a)."""
    den = np.poly(a)
    return (np.poly(a - np.outer(b, c)) - den)[1:], den


class Resonator:
    """Steady-state Kalman resonator at ``f0_hz`` for samples at ``fs`` (Hz)."""

    def __init__(self, f0_hz: float, fs: float, bandwidth_hz: float = 1.0):
        self.f0_hz, self.fs = f0_hz, fs
        self.q = _process_noise(f0_hz, fs, bandwidth_hz)
        self.kf = design(f0_hz, fs, self.q)
        self.gain, _ = steady_state(self.kf)
        self.a = (np.eye(3) - self.gain @ self.kf.H) @ self.kf.F
        # z = p + i·q: one complex-numerator filter gives both. Its numerator has the root z = 1 (no gain at
        # 0 Hz); taken out, it is y's first difference, exact in floating point, so that no part of an offset
        # however large reaches the poles (kept in the coefficients, rounding let 5e-6 of it through at 100 kHz)
        num, self.den = transfer(self.a, self.gain[:, 0], np.array([1.0, 1j, 0.0]))
        self.num = np.array([num[0], num[0] + num[1]])  # num / (1 − z⁻¹); the remainder, num.sum(), is rounding

    def run(self, y: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Filter ``y`` (channels, n). Returns z = p + i·q (channels, n) and the new state.

        ``state`` is (channels, 4) complex: the last sample, then the lfilter memory; None starts as if each
        channel's first sample had always been its value (its offset leaves no transient).
        """
        if state is None:
            state = np.zeros((y.shape[0], self.den.size), complex)  # the last sample, the memory of 3 poles
            state[:, 0] = y[:, 0] if y.shape[1] else 0.0
        step = np.diff(y, axis=-1, prepend=state[:, :1].real)
        z, memory = lfilter(self.num, self.den, step, axis=-1, zi=state[:, 1:])
        return z, np.concatenate([y[:, -1:] if y.shape[1] else state[:, :1], memory], axis=1)

    def response(self, omega: float) -> complex:
        """Complex gain from a real input cos(ωk) to the e^{iωk} part of z, ω in rad/sample (1 at ω₀)."""
        return analytic_gain(self.a, self.gain[:, 0], omega)


def analytic_gain(a: np.ndarray, b: np.ndarray, omega: float) -> complex:
    """e^{iωk} part of z = p + i·q (the first two states) for x_k = a x_{k−1} + b cos(ωk)."""
    z = complex(math.cos(omega), math.sin(omega))
    x = np.linalg.solve(z * np.eye(a.shape[0]) - a, b * z)  # the state per unit input e^{iωk}
    return complex(x[0] + 1j * x[1]) / 2


@lru_cache(maxsize=64)
def _process_noise(f0_hz: float, fs: float, bandwidth_hz: float) -> float:
    """Process-noise variance (R = 1) that puts the −3 dB point ``bandwidth_hz`` above f0."""
    w0, w3 = 2 * math.pi * f0_hz / fs, 2 * math.pi * (f0_hz + bandwidth_hz) / fs

    def gain_ratio(log_q: float) -> float:
        kf = design(f0_hz, fs, math.exp(log_q))
        k, _ = steady_state(kf)
        a = (np.eye(3) - k @ kf.H) @ kf.F
        return abs(analytic_gain(a, k[:, 0], w3)) / abs(analytic_gain(a, k[:, 0], w0)) - 1 / math.sqrt(2)

    return math.exp(brentq(gain_ratio, math.log(1e-14), math.log(1e2), xtol=1e-6))
