"""Kalman smoothing of a near-sinusoidal signal, designed with filterpy, run in bulk.

State model (per channel): a rotating phasor x = (p, q) with p the signal,
x_k = R(ω₀/fs)·x_{k−1} + w, y_k = p_k + v, with white process noise w that lets
amplitude, phase and frequency wander. z = p + i·q then tracks the signal's
analytic form A·e^{i(ωt+φ)}.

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
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import solve_discrete_are
from scipy.optimize import brentq
from scipy.signal import lfilter

__all__ = ["Resonator", "design", "steady_state", "analytic_gain"]


def design(f0_hz: float, fs: float, q: float) -> KalmanFilter:
    """The filterpy filter of the rotating-phasor model (R = 1, Q = q·I)."""
    kf = KalmanFilter(dim_x=2, dim_z=1)
    th = 2 * math.pi * f0_hz / fs
    kf.F = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    kf.H = np.array([[1.0, 0.0]])
    kf.R = np.array([[1.0]])
    kf.Q = q * np.eye(2)
    kf.P = np.eye(2)
    return kf


def steady_state(kf: KalmanFilter) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state gain K (2, 1) and prior covariance P (2, 2) from the discrete Riccati equation."""
    p = solve_discrete_are(kf.F.T, kf.H.T, kf.Q, kf.R)
    k = p @ kf.H.T @ np.linalg.inv(kf.H @ p @ kf.H.T + kf.R)
    return k, p


class Resonator:
    """Steady-state Kalman resonator at ``f0_hz`` for samples at ``fs`` (Hz)."""

    def __init__(self, f0_hz: float, fs: float, bandwidth_hz: float = 1.0):
        self.f0_hz, self.fs = f0_hz, fs
        self.q = _process_noise(f0_hz, fs, bandwidth_hz)
        self.kf = design(f0_hz, fs, self.q)
        self.gain, _ = steady_state(self.kf)
        self.a = a = (np.eye(2) - self.gain @ self.kf.H) @ self.kf.F
        b = self.gain[:, 0]
        # x_k = a x_{k-1} + b y_k  →  X(z) = (I − a z⁻¹)⁻¹ b Y(z), common denominator
        self.den = np.array([1.0, -np.trace(a), np.linalg.det(a)])
        adj = np.array([[a[1, 1], -a[0, 1]], [-a[1, 0], a[0, 0]]])  # adj(I z − a) = z I − adj(a)
        # z = p + i·q shares the denominator: one complex-numerator filter gives both
        self.num = np.array([b[0] + 1j * b[1], -((adj @ b)[0] + 1j * (adj @ b)[1]), 0.0])

    def run(self, y: np.ndarray, state: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Filter ``y`` (channels, n). Returns z = p + i·q (channels, n) and the new state.

        ``state`` is the (channels, 2) complex lfilter memory, or None to start from zero.
        """
        if state is None:
            state = np.zeros((y.shape[0], 2), complex)
        return lfilter(self.num, self.den, y, axis=-1, zi=state)

    def response(self, omega: float) -> complex:
        """Complex gain from a real input cos(ωk) to the e^{iωk} part of z, ω in rad/sample (1 at ω₀)."""
        return analytic_gain(self.a, self.gain[:, 0], omega)


def analytic_gain(a: np.ndarray, b: np.ndarray, omega: float) -> complex:
    """e^{iωk} part of z = p + i·q for x_k = a x_{k−1} + b cos(ωk)."""
    z = complex(math.cos(omega), math.sin(omega))
    (a00, a01), (a10, a11) = a.tolist()
    b0, b1 = float(b[0]) * z, float(b[1]) * z
    det = (z - a00) * (z - a11) - a01 * a10  # the state per unit input e^{iωk}: (zI − a)⁻¹ b z, 2×2
    x0, x1 = ((z - a11) * b0 + a01 * b1) / det, (a10 * b0 + (z - a00) * b1) / det
    return (x0 + 1j * x1) / 2


@lru_cache(maxsize=64)
def _process_noise(f0_hz: float, fs: float, bandwidth_hz: float) -> float:
    """Process-noise variance (R = 1) that puts the −3 dB point ``bandwidth_hz`` above f0."""
    w0, w3 = 2 * math.pi * f0_hz / fs, 2 * math.pi * (f0_hz + bandwidth_hz) / fs

    def gain_ratio(log_q: float) -> float:
        kf = design(f0_hz, fs, math.exp(log_q))
        k, _ = steady_state(kf)
        a = (np.eye(2) - k @ kf.H) @ kf.F
        return abs(analytic_gain(a, k[:, 0], w3)) / abs(analytic_gain(a, k[:, 0], w0)) - 1 / math.sqrt(2)

    return math.exp(brentq(gain_ratio, math.log(1e-14), math.log(1e2), xtol=1e-6))
