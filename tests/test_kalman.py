"""The steady-state Kalman resonator against filterpy itself."""

import numpy as np
import pytest

from monitor.dsp.kalman import Resonator

F0, FS = 16.167, 1000.0


def test_riccati_gain_equals_iterating_filterpy():
    r = Resonator(F0, FS, 1.0)
    kf = r.kf
    kf.x, kf.P = np.zeros((3, 1)), np.eye(3) * 1e3
    for v in np.random.default_rng(0).normal(size=20000):
        kf.predict()
        kf.update(np.array([[v]]))
    np.testing.assert_allclose(kf.K, r.gain, rtol=1e-6)


def test_bulk_recursion_equals_filterpys_steady_state_loop():
    r = Resonator(F0, FS, 1.0)
    rng = np.random.default_rng(1)
    y = np.cos(2 * np.pi * F0 / FS * np.arange(600)) + 0.1 * rng.normal(size=600)
    kf = r.kf
    # the state the filter holds after y's first sample for ever (Resonator.run starts there: no offset transient)
    kf.x, kf.K = np.linalg.solve(np.eye(3) - r.a, r.gain) * y[0], r.gain
    ref = []
    for v in y:
        kf.predict_steadystate()
        kf.update_steadystate(np.array([[v]]))
        ref.append(kf.x[:, 0].copy())
    ref = np.array(ref)
    first, state = r.run(y[None, :300], None)  # two blocks: the state carries over
    second, _ = r.run(y[None, 300:], state)
    z = np.concatenate([first, second], axis=1)[0]
    assert np.max(np.abs(z.real - ref[:, 0])) < 1e-10 and np.max(np.abs(z.imag - ref[:, 1])) < 1e-10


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


def test_an_offset_is_no_part_of_the_phasor_from_the_first_sample_and_after_a_step():
    """A displacement sensor's static position (or the box's sag) on a channel: before, 20 mm beside a 2 mm
    motion leaked through the resonator into every segment and the window read 'amplitude changing'."""
    r = Resonator(F0, FS, 1.0)
    w = 2 * np.pi * F0 / FS
    k = np.arange(12000)
    y = 0.002 * np.cos(w * k + 0.3)
    plain, _ = r.run(y[None, :], None)
    offset = y + 0.02 + np.where(k >= 6000, -0.05, 0.0)  # an offset, then a step in it (a gateway re-zeroed)
    z, _ = r.run(offset[None, :], None)
    err = np.abs(z - plain)[0] / 0.002
    assert np.max(err[:6000]) < 1e-9  # the offset from the first sample: nothing
    assert np.max(err[7000:]) < 1e-2 and np.max(err[9000:]) < 1e-5  # the step: gone within a few seconds
    assert abs(r.response(1e-9)) < 1e-6  # no gain at 0 Hz


@pytest.mark.parametrize("fs", [1000.0, 100_000.0])
def test_an_offset_as_large_as_the_contract_allows_leaves_nothing_at_any_rate(fs):
    """The zero at 0 Hz is y's first difference, exact: kept in the numerator's coefficients, rounding let
    5e-6 of an offset through at 100 kHz, and 1000 m made every window 'amplitude changing'."""
    r = Resonator(F0, fs, 1.0)
    w = 2 * np.pi * F0 / fs
    y = 0.002 * np.cos(w * np.arange(int(3 * fs)) + 0.3)
    plain, _ = r.run(y[None, :], None)
    for offset in (1e3, 1e6):
        z, _ = r.run((y + offset)[None, :], None)
        assert np.max(np.abs(z - plain)) < 1e-9 * offset  # the offset's own rounding in y, no more
