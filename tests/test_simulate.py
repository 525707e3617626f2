"""The simulated sensor, written to MCAP by the CLI and read back."""

import json

import numpy as np
import pytest

from monitor.apps.cli import main
from monitor.constants import CHANNELS
from monitor.errors import ScenarioError
from monitor.io.contract import parse_block
from monitor.io.reader import RecordingReader
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate


def _read(path):
    reader = RecordingReader(path)
    blocks = [parse_block(m.data) for m in reader if m.topic.endswith("/centroid")]
    return reader, blocks


def _harmonic_fit(blocks, omega, seconds):
    """Amplitude of the drive-frequency component of each channel over the last ``seconds``."""
    data = np.concatenate([b.data for b in blocks], axis=1)
    fs = blocks[0].fs
    n = int(seconds * fs)
    t = np.arange(data.shape[1])[-n:] / fs
    basis = np.stack([np.cos(omega * t), np.sin(omega * t)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, data[:, -n:].T, rcond=None)
    return 2 * np.hypot(coef[0], coef[1]), data


@pytest.fixture(scope="module")
def clean_recordings(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "--out", str(d / "b65.mcap"), "--fault", "B:0.65", "--duration", "20",
                 "--noise", "0", "--t0", "1765000000"]) == 0
    assert main(["simulate", "--out", str(d / "ok.mcap"), "--duration", "20", "--noise", "0",
                 "--t0", "1765000000"]) == 0
    return d


def test_clean_faulty_recording_has_the_harmonic_peak_to_peaks(clean_recordings, model):
    reader, blocks = _read(clean_recordings / "b65.mcap")
    assert reader.complete and len(blocks) == 200
    pp, data = _harmonic_fit(blocks, model.params.omega_rad_s, 10)
    expected = 2 * np.abs(model.harmonic({"B": 0.65}))
    np.testing.assert_allclose(pp, expected, rtol=1e-3)
    # and the sampled max - min agrees too (sampling at 1 kHz misses the crest by < 0.2 %)
    tail = data[:, -10000:]
    np.testing.assert_allclose(tail.max(1) - tail.min(1), expected, rtol=2e-3)


def test_faulty_screen_rocks_where_a_healthy_one_does_not(clean_recordings, model):
    _, faulty = _read(clean_recordings / "b65.mcap")
    _, healthy = _read(clean_recordings / "ok.mcap")
    pf, _ = _harmonic_fit(faulty, model.params.omega_rad_s, 10)
    ph, _ = _harmonic_fit(healthy, model.params.omega_rad_s, 10)
    for ch in (CHANNELS.index("theta_x"), CHANNELS.index("theta_y")):
        assert pf[ch] > 1e-6  # µrad-scale rocking
        assert ph[ch] < 1e-6 * pf[ch]


def test_recording_layout_follows_the_contract(clean_recordings):
    reader = RecordingReader(clean_recordings / "b65.mcap")
    msgs = list(reader)
    assert {m.topic for m in msgs} == {"screens/s1/centroid"}
    assert {m.schema for m in msgs} == {"vibscreen.CentroidBlock"}
    for m in msgs[:5]:
        assert m.log_time_ns == round(json.loads(m.data)["t0"] * 1e9)
    (name, truth), = reader.metadata
    assert name == "scenario"
    assert truth["screen_id"] == "s1" and truth["fault_group"] == "B" and float(truth["health"]) == 0.65
    seqs = [json.loads(m.data)["seq"] for m in msgs]
    assert seqs == list(range(len(msgs)))


def test_noise_has_the_requested_rms(model):
    clean = list(simulate(model, Scenario(duration_s=2, noise_um=0, seed=3)))
    noisy = list(simulate(model, Scenario(duration_s=2, noise_um=10, seed=3)))
    diff = np.concatenate([n.data - c.data for n, c in zip(noisy, clean)], axis=1)
    np.testing.assert_allclose(diff.std(axis=1), 10e-6, rtol=0.05)


def test_same_seed_same_data(model):
    a = list(simulate(model, Scenario(duration_s=1, seed=5)))
    b = list(simulate(model, Scenario(duration_s=1, seed=5)))
    c = list(simulate(model, Scenario(duration_s=1, seed=6)))
    assert all(np.array_equal(x.data, y.data) for x, y in zip(a, b))
    assert not np.array_equal(a[0].data, c[0].data)


def test_start_up_ramp_passes_resonance_then_settles(model):
    blocks = list(simulate(model, Scenario(duration_s=20, ramp_s=5, noise_um=0)))
    y = np.concatenate([b.data[1] for b in blocks])
    early, late = np.ptp(y[1000:4000]), np.ptp(y[-2000:])
    assert early > 1.5 * late  # resonance during the run-up (paper, Fig. 5)
    assert late == pytest.approx(2 * abs(model.harmonic()[1]), rel=2e-3)


def test_step_fault_appears_at_onset(model):
    blocks = list(simulate(model, Scenario(duration_s=12, fault_group="C", fault_health=0.5,
                                           onset_s=6, noise_um=0)))
    tx = np.concatenate([b.data[3] for b in blocks])
    assert np.ptp(tx[1000:5900]) < 1e-12
    assert np.ptp(tx[-2000:]) == pytest.approx(2 * abs(model.harmonic({"C": 0.5})[3]), rel=2e-3)


def test_load_drift_moves_amplitude_within_its_bound(model):
    sc = Scenario(duration_s=60, load_drift=0.1, noise_um=0, seed=1)
    masses = [sc.mass_at(t) for t in np.arange(0, 600, 0.5)]
    assert 0.9 <= min(masses) and max(masses) <= 1.1 and np.ptp(masses) > 0.05


@pytest.mark.parametrize("kw", [dict(fault_group="E"), dict(fault_health=0.0), dict(block=0),
                                dict(degrade=(5.0, 1.0))])
def test_bad_scenarios_are_refused(kw):
    with pytest.raises(ScenarioError):
        Scenario(**kw)


def test_cli_reports_bad_options(tmp_path, capsys):
    assert main(["simulate", "--out", str(tmp_path / "x.mcap"), "--fault", "Q:0.5"]) == 2
    assert "fault group" in capsys.readouterr().err


def test_two_screens_interleave_in_time(tmp_path):
    out = tmp_path / "two.mcap"
    assert main(["simulate", "--out", str(out), "--screen", "a", "--screen", "b", "--duration", "2",
                 "--fault", "D:0.5"]) == 0
    reader, blocks = _read(out)
    assert [b.screen_id for b in blocks[:4]] == ["a", "b", "a", "b"]
    assert [b.t0 for b in blocks] == sorted(b.t0 for b in blocks)
    assert len(reader.metadata) == 2
