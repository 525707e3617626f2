"""The rolling window kept as arrays, and its phase fit, against the segments it was given.

The window's arrays are the last ``window_s`` seconds of segments whatever its room (grown from one
row, compacted, cleared and reused, a change of channel count); the phase's steadiness is the weighted
least-squares quadratic's residual as :func:`numpy.polyfit` finds it, and stays finite (zero) when
fewer than three segments carry motion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from monitor.dsp.kalman import Resonator
from monitor.dsp.window import Rolling, Segment, amplitudes

RES = Resonator(16.0, 1000.0, 1.0)


def _segments(rng: np.random.Generator, k: int, seg_s: float, channels: int = 6, moving=None) -> list[Segment]:
    out = []
    for i in range(k):
        t = seg_s * (i + 0.5)
        amp = np.abs(rng.normal(1.0, 0.1, channels)) * 1e-3 * (1.0 if moving is None else moving(i))
        phase = 2 * math.pi * 0.3 * t + 0.05 * t * t + rng.normal(0, 0.02)
        ph = amp * np.exp(1j * (phase + rng.normal(0, 0.1, channels)))
        out.append(Segment(t, seg_s, int(rng.integers(90, 110)), ph, rng.random(channels) * 1e-12))
    return out


def _kept(segs: list[Segment], window_s: float) -> list[Segment]:
    """The window by its definition: the latest segments spanning less than ``window_s``."""
    last = segs[-1].t
    return [s for s in segs if last - s.t < window_s - 1e-9]


def _check(r: Rolling, want: list[Segment]) -> None:
    t, n, ph, noise2 = r.arrays()
    assert len(r) == len(want) and r.span == pytest.approx(want[-1].t - want[0].t + want[-1].dt, abs=1e-12)
    assert np.array_equal(t, [s.t for s in want]) and np.array_equal(n, [s.n for s in want])
    assert np.array_equal(ph, [s.phasor for s in want]) and np.array_equal(noise2, [s.noise2 for s in want])


@pytest.mark.parametrize("capacity", [1, 3, 128])
def test_the_window_holds_its_segments_however_it_grows_is_cleared_and_changes_channels(capacity):
    rng = np.random.default_rng(capacity)
    r = Rolling(60.0, capacity)  # 60 s of 0.01 s segments: 6000 rows, far beyond the first room
    segs = _segments(rng, 9000, 0.01)
    for i, s in enumerate(segs):
        r.update(s)
        if i in (0, 2, 700, 5999, 8999):
            _check(r, _kept(segs[:i + 1], 60.0))
    t = r.arrays()[0]
    with pytest.raises(ValueError, match="read-only"):
        t[0] = 0.0
    r.clear()
    assert len(r) == 0 and r.span == 0.0 and r.arrays()[2].shape[0] == 0
    again = _segments(rng, 50, 0.5)
    for s in again:
        r.update(s)
    _check(r, _kept(again, 60.0))
    three = _segments(rng, 4, 0.5, channels=3)  # another channel count: a new window
    for s in three:
        r.update(s)
    _check(r, three)


def _phase_rms_by_polyfit(r: Rolling) -> float:
    t, n, ph, _ = r.arrays()
    main = int(np.argmax(np.abs(ph).sum(axis=0)))
    wts = n * np.abs(ph[:, main]) ** 2
    phase = np.unwrap(np.angle(ph[:, main]))
    coef = np.polyfit(t, phase, 2, w=np.sqrt(wts))
    return float(np.sqrt(wts @ (phase - np.polyval(coef, t)) ** 2 / wts.sum()))


def test_the_phase_steadiness_is_the_weighted_quadratic_fit_s_residual():
    rng = np.random.default_rng(3)
    r = Rolling(10.0)
    moving = [None, lambda i: float(i % 3 != 1)]  # all segments move; a third stand still (no weight)
    for m in moving:
        r.clear()
        for s in _segments(rng, 150, 0.1, moving=m):
            r.update(s)
        got = amplitudes(r, RES).phase_rms
        assert got > 0.005 and got == pytest.approx(_phase_rms_by_polyfit(r), rel=1e-9)


@pytest.mark.parametrize("weighed", [0, 1, 2])
def test_fewer_than_three_moving_segments_give_a_finite_steadiness_and_amplitudes(weighed):
    rng = np.random.default_rng(weighed)
    r = Rolling(10.0)
    for s in _segments(rng, 100, 0.1, moving=lambda i: float(i in (10, 60)[:weighed])):
        r.update(s)
    a = amplitudes(r, RES)
    assert np.all(np.isfinite(a.z)) and np.all(np.isfinite(a.var)) and math.isfinite(a.frequency_hz)
    assert math.isfinite(a.phase_rms)  # no motion at all: the segments weigh alike, their phases are noise
    if weighed:  # one or two moving segments: a line explains their phases
        assert a.phase_rms == pytest.approx(0.0, abs=1e-12)
