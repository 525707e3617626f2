"""The steady-state Kalman resonator against filterpy itself."""

import numpy as np
import pytest

from monitor.dsp.kalman import Resonator

F0, FS = 16.167, 1000.0


def test_riccati_gain_equals_iterating_filterpy():
    r = Resonator(F0, FS, 1.0)
    kf = r.kf
    kf.x, kf.P = np.zeros((2, 1)), np.eye(2) * 1e3
    for v in np.random.default_rng(0).normal(size=20000):
        kf.predict()
        kf.update(np.array([[v]]))
    np.testing.assert_allclose(kf.K, r.gain, rtol=1e-6)


def test_bulk_recursion_equals_filterpys_steady_state_loop():
    r = Resonator(F0, FS, 1.0)
    rng = np.random.default_rng(1)
    y = np.cos(2 * np.pi * F0 / FS * np.arange(600)) + 0.1 * rng.normal(size=600)
    kf = r.kf
    kf.x, kf.K = np.zeros((2, 1)), r.gain
    ref = []
    for v in y:
        kf.predict_steadystate()
        kf.update_steadystate(np.array([[v]]))
        ref.append(kf.x[:, 0].copy())
    ref = np.array(ref)
    first, state = r.run(y[None, :300], None)  # two blocks: the state carries over
    second, _ = r.run(y[None, 300:], state)
    z = np.concatenate([first, second], axis=1)[0]
    assert np.max(np.abs(z.real - ref[:, 0])) < 1e-12 and np.max(np.abs(z.imag - ref[:, 1])) < 1e-12


def test_bandwidth_and_unit_gain():
    for bw in (0.5, 1.0, 2.0):
        r = Resonator(F0, FS, bw)
        assert abs(r.response(2 * np.pi * F0 / FS)) == pytest.approx(1.0, abs=1e-9)
        assert abs(r.response(2 * np.pi * (F0 + bw) / FS)) == pytest.approx(2 ** -0.5, rel=1e-3)
        assert abs(r.response(-2 * np.pi * F0 / FS)) < 1e-9  # the image is rejected


def test_drifted_speed_is_read_exactly_once_the_gain_is_divided_out():
    r = Resonator(F0, FS, 1.0)
    f = F0 * 1.02
    w = 2 * np.pi * f / FS
    k = np.arange(20000)
    y = 3.0 * np.cos(w * k + 0.4)
    z, _ = r.run(y[None, :], None)
    tail = z[0, 5000:] * np.exp(-1j * w * k[5000:])
    amp = np.mean(tail) / r.response(w)
    assert abs(amp) == pytest.approx(3.0, rel=1e-5) and np.angle(amp) == pytest.approx(0.4, abs=1e-5)
    assert abs(np.mean(tail)) < 3.0 * 0.99  # without the correction it would be biased
