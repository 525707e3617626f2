"""Commissioning an as-built screen: learned, persisted across restarts, refused, restarted; the as-built simulator."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import zenoh

from monitor.apps.simulate import write_simulation
from monitor.constants import BaselineSource
from monitor.errors import ConfigError
from monitor.io.baseline_store import BaselineFiles
from monitor.live.publisher import stream
from monitor.live.transport import loopback
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline.config import MonitorConfig, PipelineSettings
from monitor.pipeline.core import Pipeline
from monitor.records import Alert, Features

from .zenoh_helpers import Collector, client, daemon, wait_until

T0 = 1765000000.0
MODEL = ScreenModel()
LEARN = MonitorConfig(pipeline=PipelineSettings(baseline="learn", commissioning_s=60.0))
LEARN_TOML = '[pipeline]\nbaseline = "learn"\ncommissioning_s = 60.0\n'


def as_built(**kw) -> Scenario:
    """As-built screen 7, load drifting ±12 %, speed wandering ±0.6 %."""
    return Scenario(**{"screen_id": "ab", "as_built": 7, "load_drift": 0.12, "speed_wander": 0.006, "seed": 7,
                       "t0": T0, **kw})


def after(sc: Scenario, **kw) -> Scenario:
    """The same screen carrying on right after ``sc`` (no gap in the samples)."""
    return replace(sc, t0=sc.t0 + round(sc.duration_s * sc.fs) / sc.fs, seed=sc.seed + 100, **kw)


def feed(p: Pipeline, sc: Scenario) -> tuple[list[Features], list[Alert]]:
    out = [o for b in simulate(MODEL, sc) for o in p.update(b)]
    return [o for o in out if isinstance(o, Features)], [o for o in out if isinstance(o, Alert)]


def test_the_as_built_simulator_is_not_the_drawing_and_its_recording_says_so(tmp_path):
    sc = as_built(duration_s=2.0, noise_um=0.0)
    drawn = np.concatenate([b.data for b in simulate(MODEL, replace(sc, as_built=None))], axis=1)
    built = np.concatenate([b.data for b in simulate(MODEL, sc)], axis=1)
    again = np.concatenate([b.data for b in simulate(MODEL, sc)], axis=1)
    assert np.array_equal(built, again)  # a seed is one screen
    assert np.ptp(drawn[3]) < 1e-9 < 1e-7 < np.ptp(built[3])  # the drawing does not roll; the as-built one does
    assert not np.allclose(built[:3], drawn[:3], rtol=0.005)
    write_simulation(MODEL, [sc], tmp_path / "ab.mcap")
    from monitor.io.reader import RecordingReader

    reader = RecordingReader(tmp_path / "ab.mcap")
    list(reader)
    meta = dict(reader.metadata)["scenario"]
    truth = json.loads(meta["as_built_truth"])
    assert meta["as_built"] == "7" and truth["seed"] == 7 and len(truth["stiffness"]) == 4
    assert float(meta["speed_wander"]) == 0.006


def test_an_as_built_screen_is_never_faulty_against_the_model_and_commissioned_finds_a_fault():
    healthy = as_built(duration_s=80.0)
    feats, alerts = feed(Pipeline(), healthy)  # the nominal model only
    assert not alerts and not [f for f in feats if f.state == "faulty"]
    assert feats[-1].baseline == "model" and feats[-1].as_built_deviation > 0.003  # it knows it is off

    p = Pipeline(LEARN)
    feats, alerts = feed(p, healthy)
    assert any(f.commissioning.startswith("learning") for f in feats)
    snap = p.snapshot("ab")
    assert snap.baseline.source == BaselineSource.LEARNED and snap.baseline.calibration is not None
    assert not alerts and p.summary("ab")["state"] == "healthy"
    assert feats[-1].baseline == "learned" and feats[-1].misfit < 0.002

    feats, alerts = feed(p, after(healthy, duration_s=40.0, fault_group="B", fault_health=0.6))
    s = p.summary("ab")
    assert (s["state"], s["location"]) == ("faulty", "B") and s["health"] == pytest.approx(0.6, abs=0.03)
    first = [a for a in alerts if a.active][0]
    assert first.location == "B" and first.time - (T0 + 80.0) < 30.0


@pytest.mark.parametrize("seed,group", [(1, "C"), (2, "B")])
def test_commissioning_is_refused_on_an_as_built_screen_that_is_already_faulty(seed, group):
    p = Pipeline(LEARN)
    feats, alerts = feed(p, as_built(as_built=seed, duration_s=80.0, fault_group=group, fault_health=0.4))
    snap = p.snapshot("ab")
    assert snap.baseline.source == BaselineSource.MODEL and "faulty" in snap.learning_aborted
    assert f"group {group}" in snap.learning_aborted and feats[-1].commissioning.startswith("refused")


def test_commissioning_survives_a_daemon_restart_and_restarts_on_request(tmp_path):
    state, config = tmp_path / "state", tmp_path / "learn.toml"
    config.write_text(LEARN_TOML)
    healthy = as_built(duration_s=80.0)
    stored = state / "ab.baseline.json"
    with daemon(tmp_path / "rec1", "--state-dir", str(state), "--config", str(config)) as (port, _, lines):
        with client(port) as s:
            stream(s, MODEL, [healthy], speed=0)
            assert wait_until(stored.exists, 60), "".join(lines)
    learned = BaselineFiles(state).load("ab")
    assert learned is not None and learned.calibration is not None

    faulty = after(healthy, duration_s=40.0, fault_group="B", fault_health=0.6)
    with daemon(tmp_path / "rec2", "--state-dir", str(state), "--config", str(config)) as (port, _, lines):
        with client(port) as s:
            got = Collector(s)
            stream(s, MODEL, [faulty], speed=0)
            assert got.wait(lambda c: any(a["active"] for a in c.alerts), 60), "".join(lines)
            assert got.alerts[0]["location"] == "B"
            status = json.loads(list(s.get("screens/ab/status", timeout=5))[0].ok.payload.to_string())
            assert status["baseline"]["source"] == "learned" and not status["learning_baseline"]

            cmd = [sys.executable, "-m", "monitor", "commission", "ab", "--connect", loopback(port)]
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
            assert done.returncode == 0, done.stderr
            assert json.loads(done.stdout)["commissioning"] == "restarted"
            assert not stored.exists() and len(list(state.glob("ab.baseline.replaced-*.json"))) == 1
            status = json.loads(list(s.get("screens/ab/status", timeout=5))[0].ok.payload.to_string())
            assert status["learning_baseline"] and status["baseline"]["source"] == "model"

            repaired = after(faulty, duration_s=80.0, fault_group=None, fault_health=1.0)
            stream(s, MODEL, [repaired], speed=0)
            assert wait_until(stored.exists, 60), "".join(lines)
    assert len(list(state.glob("ab.baseline.replaced-*.json"))) == 1  # the first commissioning is kept


def test_commission_asks_a_monitor_and_says_so_when_there_is_none():
    from monitor.live.transport import free_port

    cmd = [sys.executable, "-m", "monitor", "commission", "ab", "--connect", loopback(free_port()),
           "--timeout", "1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and done.stderr.count("\n") == 1 and "error:" in done.stderr


def test_replay_commission_builds_the_baseline_offline_and_replay_uses_it(tmp_path):
    healthy = as_built(duration_s=80.0)
    faulty = after(healthy, duration_s=40.0, fault_group="D", fault_health=0.6)
    write_simulation(MODEL, [healthy], tmp_path / "healthy.mcap")
    write_simulation(MODEL, [faulty], tmp_path / "faulty.mcap")
    (tmp_path / "learn.toml").write_text(LEARN_TOML)
    state = tmp_path / "state"

    def replay(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "replay", *args], capture_output=True, text=True, timeout=120)

    done = replay("commission", str(tmp_path / "healthy.mcap"), "--state-dir", str(state),
                  "--config", str(tmp_path / "learn.toml"))
    assert done.returncode == 0 and done.stdout.startswith("ab: commissioned"), done.stdout + done.stderr
    done = replay(str(tmp_path / "faulty.mcap"), "--json", "--config", str(tmp_path / "learn.toml"),
                  "--state-dir", str(state))
    summary = json.loads(done.stdout.splitlines()[-1])
    assert (summary["state"], summary["location"]) == ("faulty", "D")
    assert summary["health"] == pytest.approx(0.6, abs=0.03)

    refused = replay("commission", str(tmp_path / "faulty.mcap"), "--state-dir", str(state),
                     "--config", str(tmp_path / "learn.toml"))
    assert refused.returncode == 1 and "refused" in refused.stdout
    assert BaselineFiles(state).load("ab") is not None  # a refusal leaves the commissioned baseline alone


def test_evaluate_as_built_quick_locates_every_fault_and_alerts_on_no_healthy_screen():
    done = subprocess.run([sys.executable, "-m", "monitor", "evaluate", "--as-built", "--quick", "--json", "--jobs", "1"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    o = json.loads(done.stdout)["overall"]
    assert o["commissioned"] == o["healthy_screens"] == 2
    assert o["location_accuracy_to_085"] == 1.0 and o["health_max_pp"] < 3.0
    assert o["healthy_alerts"] == 0 and o["healthy_faulty_hops"] == 0 and o["alerted_within_60s_to_080"] == 1.0



@pytest.mark.parametrize("seconds", ["2.0", "9.9", "-1", "0"])
def test_a_commissioning_too_short_to_calibrate_from_is_refused_at_load(seconds):
    """One or two windows make the calibration's regression singular (it raised in the daemon's analysis)."""
    with pytest.raises(ConfigError, match="commissioning_s must be at least 5 hops"):
        MonitorConfig.from_toml(f"[pipeline]\ncommissioning_s = {seconds}\n")

@pytest.mark.parametrize("toml, named", [("hop_s = 100.0", "got hop_s = 100.0"), ("window_s = 0.5", "got window_s = 0.5"),
                                         ("segment_s = 5.0", "got segment_s = 5.0")])
def test_a_pipeline_setting_out_of_range_is_named_not_the_commissioning_it_implies(toml, named):
    with pytest.raises(ConfigError, match=named) as got:
        MonitorConfig.from_toml(f"[pipeline]\n{toml}\n")
    assert "commissioning_s" not in str(got.value)
