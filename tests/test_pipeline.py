"""The pipeline without any I/O: decisions, start-up, gaps, baselines, sequencing."""

import math

import numpy as np
import pytest

from monitor.errors import InvalidBlock
from monitor.io.baseline_store import BaselineFiles
from monitor.io.contract import encode_block
from monitor.io.feed import feed
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline import Features, Pipeline
from monitor.pipeline.config import MonitorConfig, PipelineSettings
from monitor.records import CentroidBlock


def run(p: Pipeline, sc: Scenario, blocks=None):
    out = []
    for b in blocks if blocks is not None else simulate(p.model, sc):
        out += p.update(b)
    feats = [o for o in out if isinstance(o, Features)]
    alerts = [o for o in out if not isinstance(o, Features)]
    return feats, alerts


@pytest.mark.parametrize("group,health", [("B", 0.65), ("C", 0.85)])
def test_paper_validation_cases_clean_and_noisy(group, health):
    for noise in (0.0, 10.0):
        p = Pipeline()
        feats, _ = run(p, Scenario(duration_s=30, fault_group=group, fault_health=health, noise_um=noise, seed=2))
        s = p.summary("s1")
        assert (s["state"], s["location"]) == ("faulty", group)
        assert s["health"] == pytest.approx(health, abs=0.005 if noise == 0 else 0.015)
        assert feats[-1].health_sigma < 0.01


def test_start_up_is_unknown_and_raises_no_alert():
    p = Pipeline()
    feats, alerts = run(p, Scenario(duration_s=45, ramp_s=10, load_drift=0.1, seed=4))
    assert not alerts
    early = [f for f in feats if f.time - 1765000000 < 16]
    assert early and all(f.state == "unknown" for f in early)
    assert feats[-1].state == "healthy" and p.summary("s1")["state"] == "healthy"


def test_start_up_of_a_faulty_screen_alerts_only_once_running():
    p = Pipeline()
    feats, alerts = run(p, Scenario(duration_s=45, ramp_s=10, fault_group="D", fault_health=0.5, seed=5))
    first = min(a.time for a in alerts) - 1765000000
    assert first > 15 and alerts[0].location == "D"


def test_stopped_screen_is_unknown():
    p = Pipeline()
    feats, alerts = run(p, Scenario(duration_s=25, force=1e-6, noise_um=10))
    assert {f.state for f in feats} == {"unknown"} and not alerts
    assert p.summary("s1")["state"] == "unknown"


def test_gap_raises_and_clears_sensor_stale():
    p = Pipeline()
    blocks = list(simulate(p.model, Scenario(duration_s=40, seed=6)))
    late = [CentroidBlock(b.screen_id, b.seq, b.t0 + 8.0, b.fs, b.data) for b in blocks[200:]]
    _, alerts = run(p, None, blocks[:200] + late)
    stale = [a for a in alerts if a.kind == "sensor_stale"]
    assert [a.active for a in stale] == [True, False]
    assert stale[0].time == pytest.approx(blocks[199].t_end + 5.0)
    assert stale[1].time == pytest.approx(late[0].t0)
    assert p.snapshot("s1").gaps == 1



@pytest.mark.parametrize("sc,scale", [
    (Scenario(duration_s=40, fault_group="A", fault_health=0.5, seed=51), (0.97, 1, 1, 1, 1, 1)),  # x sensor 3 % low
    (Scenario(duration_s=40, fault_group="D", fault_health=0.7, as_built=3, seed=3), (1,) * 6),  # not commissioned
])
def test_a_fault_hidden_in_what_the_model_cannot_explain_is_unknown_not_healthy(sc, scale):
    """A fault the model's misfit hides (its evidence under the Birge ratio too small) must not read healthy."""
    p = Pipeline()
    blocks = [CentroidBlock(b.screen_id, b.seq, b.t0, b.fs, b.data * np.array(scale)[:, None])
              for b in simulate(p.model, sc)]
    feats, alerts = run(p, None, blocks)
    late = feats[len(feats) // 2:]
    assert late and not any(f.state == "healthy" for f in late)
    hidden = [f for f in late if f.state == "unknown"]
    assert all("too loosely to rule out a fault" in f.reason for f in hidden)
    assert all(f.misfit > 0.01 for f in hidden) and p.summary("s1")["state"] != "healthy"


@pytest.mark.parametrize("mass", [0.0, 2.3])
def test_a_screen_running_empty_or_overloaded_is_never_called_healthy(mass):
    """The material-mass factor is fitted within 0.5-1.6 (wider, it trades off against health where the fit is
    poorly conditioned, e.g. a sensor turned 1 degree); outside it the force takes up the mass, and D at 70 %
    read healthy 1.0. The fit's σ, scaled by its misfit, now says it cannot rule a fault out."""
    p = Pipeline()
    feats, _ = run(p, Scenario(duration_s=30, mass=mass, fault_group="D", fault_health=0.7, seed=11))
    late = feats[len(feats) // 2:]
    assert late and not any(f.state == "healthy" for f in late)
    assert all(f.location == "D" for f in late if f.state == "faulty")
    unknown = [f for f in late if f.state == "unknown"]
    assert all("the model fits the motion too loosely" in f.reason and "running empty or overloaded" in f.reason
               and "to rule out a fault" in f.reason for f in unknown)  # the misfit's uncertainty, not noise


def test_feed_counts_bad_payloads_and_never_raises():
    p = Pipeline()
    block, out = feed(p, b"{not json")
    assert block is None and out == [] and p.rejected["bad_json"] == 1
    b = next(simulate(p.model, Scenario(duration_s=0.1)))
    block, _ = feed(p, encode_block(b), key_screen="other")
    assert block is None and p.rejected["id_mismatch"] == 1


def test_sampling_rate_change_restarts_the_analysis():
    p = Pipeline()
    a = list(simulate(p.model, Scenario(duration_s=12, fs=1000.0, seed=1)))
    b = list(simulate(p.model, Scenario(duration_s=14, fs=500.0, block=50, seed=2, t0=a[-1].t_end)))
    feats, _ = run(p, None, a + b)
    assert p.snapshot("s1").fs == 500.0 and feats[-1].state == "healthy"



def test_a_gateways_clock_stamps_and_measured_rate_are_not_gaps():
    """A gateway stamping each block by its own clock (±8 ms here) and reporting a measured rate (±0.01 Hz)
    gives the features of the exact stamps (each hop at most a block later: a hop is due at a block's end, and
    the signal's time is its first block's stamp); a jump beyond the jitter, or a seq that skips, is a gap."""
    ref, p = Pipeline(), Pipeline()
    blocks = list(simulate(ref.model, Scenario(duration_s=30, fault_group="B", fault_health=0.65, seed=9)))
    f_ref, _ = run(ref, None, blocks)
    rng = np.random.default_rng(1)
    stamped = [CentroidBlock(b.screen_id, b.seq, b.t0 + rng.uniform(-0.008, 0.008), b.fs + rng.uniform(-0.01, 0.01),
                             b.data) for b in blocks]
    feats, _ = run(p, None, stamped)
    assert [f.time for f in feats] == pytest.approx([f.time + 0.1 for f in f_ref], abs=0.11)
    assert [f.health for f in feats] == pytest.approx([f.health for f in f_ref], abs=0.005)
    assert p.snapshot("s1").gaps == 0 and not p.rejected and p.summary("s1")["location"] == "B"
    late = [CentroidBlock("s1", b.seq + (i >= 200), b.t0 + 0.03 * (i >= 100) + 0.005 * (i >= 200), b.fs, b.data)
            for i, b in enumerate(blocks)]  # 30 ms lost before block 100; a seq skipped and 5 ms before block 200
    q = Pipeline()
    run(q, None, late)
    assert q.snapshot("s1").gaps >= 2


def test_learned_baseline_is_persisted_and_never_learned_from_a_faulty_screen(tmp_path):
    cfg = MonitorConfig(pipeline=PipelineSettings(baseline="learn", commissioning_s=10.0))
    store = BaselineFiles(tmp_path)
    p = Pipeline(cfg, baselines=store)
    run(p, Scenario(screen_id="ok", duration_s=30, mass=1.1, seed=3))
    learned = store.load("ok")
    assert learned is not None and learned.source == "learned" and learned.learned_from_s >= 10
    # with more material, θz_pp is lower than the model's Table 1 figure, and the learned baseline knows it
    assert learned.theta_z_pp < p.model_baseline.theta_z_pp
    again = Pipeline(cfg, baselines=store)  # a restart loads it
    feats, _ = run(again, Scenario(screen_id="ok", duration_s=14, mass=1.1, seed=4))
    assert feats[-1].baseline == "learned" and abs(feats[-1].delta_theta_z_pp) < 0.02 * learned.theta_z_pp
    bad = Pipeline(cfg, baselines=store)
    run(bad, Scenario(screen_id="sick", duration_s=30, fault_group="B", fault_health=0.5, seed=5))
    assert store.load("sick") is None
    assert "faulty" in bad.snapshot("sick").learning_aborted



@pytest.mark.parametrize("damage", ["", "{", '{"theta_z_pp": "x"}', "[]"])
def test_an_unreadable_baseline_costs_only_its_screen_and_is_kept_aside(tmp_path, damage):
    """A damaged baseline file (a power cut, a hand edit) neither stops the other screens' analysis in the
    same batch nor is lost: it is moved aside and its screen commissions afresh, and saves a new one."""
    cfg = MonitorConfig(pipeline=PipelineSettings(baseline="learn", commissioning_s=10.0))
    (tmp_path / "s1.baseline.json").write_text(damage)
    p = Pipeline(cfg, baselines=BaselineFiles(tmp_path))
    a = list(simulate(p.model, Scenario(screen_id="s2", duration_s=30, seed=1)))
    b = list(simulate(p.model, Scenario(screen_id="s1", duration_s=30, seed=2)))
    got = p.update_many([x for pair in zip(a, b) for x in pair], isolate=True)
    assert not [g for g in got if isinstance(g, InvalidBlock)] and set(p.screen_ids) == {"s1", "s2"}
    aside = list(tmp_path.glob("s1.baseline.unreadable-*.json"))
    assert len(aside) == 1 and aside[0].read_text() == damage
    assert BaselineFiles(tmp_path).load("s1").source == "learned"  # commissioned afresh from these 30 s


def test_a_baseline_that_cannot_be_read_now_is_left_alone_and_its_blocks_refused_until_it_can(tmp_path):
    """An I/O error is not damage: the file stays, the screen is not commissioned afresh (a weak spring
    would become its reference), its blocks are refused and counted, the other screens go on."""
    cfg = MonitorConfig(pipeline=PipelineSettings(baseline="learn", commissioning_s=10.0))
    stored = tmp_path / "s1.baseline.json"
    stored.mkdir()  # reading it is an OSError (IsADirectoryError), as EMFILE or EIO would be
    p = Pipeline(cfg, baselines=BaselineFiles(tmp_path))
    a = list(simulate(p.model, Scenario(screen_id="s2", duration_s=12, seed=1)))
    b = list(simulate(p.model, Scenario(screen_id="s1", duration_s=12, seed=2)))
    got = p.update_many([x for pair in zip(a, b) for x in pair], isolate=True)
    refused = [g for g in got if isinstance(g, InvalidBlock)]
    assert len(refused) == len(b) and {g.reason for g in refused} == {"baseline_unavailable"}
    assert "s1's learned baseline cannot be read" in str(refused[0]) and set(p.screen_ids) == {"s2"}
    assert stored.is_dir() and [f.name for f in tmp_path.iterdir()] == ["s1.baseline.json"]  # nothing moved
    stored.rmdir()  # readable again (here: no baseline): the next block starts the screen
    assert not isinstance(p.update_many(b[:1])[0], InvalidBlock) and "s1" in p.screen_ids

def test_noise_estimate_follows_the_sensor():
    for noise in (5.0, 20.0):
        p = Pipeline()
        feats, _ = run(p, Scenario(duration_s=14, noise_um=noise, drive_hz=16.167 * 0.98, seed=8))
        est = np.array(list(feats[-1].noise_rms.values()))
        np.testing.assert_allclose(est, noise * 1e-6, rtol=0.1)


def test_features_carry_the_papers_quantities():
    p = Pipeline()
    feats, _ = run(p, Scenario(duration_s=14, fault_group="A", fault_health=0.5, noise_um=0))
    f = feats[-1]
    assert f.delta_theta_z_pp < 0 and f.slope_theta_x_theta_z > 0 and f.slope_theta_y_theta_z < 0  # Table 3
    assert f.location_paper == "A" and math.isclose(f.frequency_hz, 16.167, rel_tol=1e-3)
    y = p.model.harmonic({"A": 0.5})
    assert f.pp["theta_x"] == pytest.approx(2 * abs(y[3]), rel=2e-3)


def test_a_bogus_future_time_does_not_block_the_stream_for_ever():
    p = Pipeline()
    blocks = list(simulate(p.model, Scenario(duration_s=30, fault_group="C", fault_health=0.5, seed=9)))
    bogus = CentroidBlock("s1", 50, blocks[50].t0 + 1e6, 1000.0, blocks[50].data)
    out = []
    for i, b in enumerate(blocks):
        if i == 50:
            out += p.update(bogus)
            continue
        try:
            out += p.update(b)
        except InvalidBlock as e:
            assert e.reason == "out_of_order"
    assert p.summary("s1")["location"] == "C"  # analysis resumed after 19 refused blocks
    assert p.snapshot("s1").blocks == len(blocks) - 19  # the bogus one counted, 19 refused
