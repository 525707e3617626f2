"""Tuning on the shipped recordings: the chosen settings, replayed, meet the tuning report."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.diagnosis.alerts import AlertSettings
from monitor.pipeline.config import MonitorConfig
from replay.replay import replay
from replay.tune import CannotTune, Screen, Truth, json_safe, score, truth_of, tune

RECORDINGS = Path(__file__).parent.parent / "recordings"


def test_tune_writes_settings_that_replay_to_its_own_report(tmp_path):
    out, png = tmp_path / "tuned.toml", tmp_path / "tradeoff.png"
    proc = subprocess.run([sys.executable, "-m", "replay", "tune", str(RECORDINGS), "--out", str(out),
                           "--png", str(png), "--json"], capture_output=True, text=True, check=True)
    report = json.loads(proc.stdout)
    chosen = report["chosen"]
    assert png.read_bytes()[:4] == b"\x89PNG"
    cfg = MonitorConfig.load(out)
    assert (cfg.alerts.warning, cfg.alerts.on_delay_s) == (chosen["warning"], chosen["on_delay_s"])
    pairs: list[tuple[Truth, list]] = []
    for path in sorted(RECORDINGS.glob("*.mcap")):
        result = replay([path], cfg)
        metas = {m["screen_id"]: m for f in result.files for m in f.scenarios}
        for sid in result.screen_ids:
            st = result.snapshot(sid)
            alerts = [a for a in result.alerts if a.screen_id == sid]
            pairs.append((truth_of(metas[sid], st.t_first, st.t_last), alerts))
    replayed = score(pairs)
    for k in ("detection_rate", "false_per_screen_hour", "mean_delay_s", "detected", "false_alerts"):
        assert replayed[k] == chosen[k], k
    assert len(report["rows"]) > 50


def test_score_counts_false_and_late_alerts():
    from monitor.records import Alert

    def alert(t, loc, active=True):
        return Alert("s", t, "spring_fault", "warning", active, loc, None, 0.5, "")

    healthy = Truth("h", None, None, 0.5)
    faulty = Truth("f", "B", 100.0, 0.5)
    r = score([(healthy, [alert(10, "A"), alert(20, "A", False)]),
               (faulty, [alert(50, "B"), alert(60, "B", False), alert(130, "B")])])
    assert r["detected"] == 1 and r["faulty_screens"] == 1
    assert r["false_alerts"] == 2  # the healthy screen's, and the one before the onset
    assert r["mean_delay_s"] == 30.0 and r["false_per_screen_hour"] == 2.0


def test_an_alert_raised_after_the_repair_is_false_and_the_time_after_it_healthy():
    from monitor.records import Alert
    meta = {"screen_id": "f", "fault_group": "B", "health": "0.8", "onset_s": "0", "clear_s": "900", "t0": "0"}
    truth = truth_of(meta, 0.0, 3600.0)
    assert truth.clear == 900.0 and truth.healthy == pytest.approx(0.75)
    alerts = [Alert("f", t, "spring_fault", "warning", on, "B", None, 0.8, "") for t, on in
              [(20, True), (950, False), (2000, True)]]  # found, cleared after the repair, then raised again
    r = score([(truth, alerts)])
    assert r["detected"] == 1 and r["false_alerts"] == 1 and r["false_per_healthy_hour"] == pytest.approx(1 / 0.75)
    late = alerts[2:]  # raised only after the repair: no detection, a false alert
    assert (score([(truth, late)])["detected"], score([(truth, late)])["false_alerts"]) == (0, 1)
    plain = score([(truth_of({**meta, "clear_s": ""}, 0.0, 3600.0), late)])  # never repaired: it was found
    assert (plain["detected"], plain["false_alerts"]) == (1, 0)


def test_alert_settings_that_a_repaired_group_could_never_clear_are_refused():
    from monitor.errors import ConfigError
    with pytest.raises(ConfigError, match="warning \\+ hysteresis must be at most 0.99"):
        AlertSettings(warning=0.95, hysteresis=0.05)
    assert AlertSettings(warning=0.95, hysteresis=0.03).warning == 0.95


def test_tunes_alerts_are_the_pipelines_for_the_same_settings(tmp_path):
    """Tune re-runs the alert tracker on the recorded decisions; with each hop's fitted health per group it
    holds an alert on a hop judged healthy for want of evidence as the pipeline does: the same alerts."""
    from monitor.physics.model import ScreenModel
    from monitor.physics.scenario import Scenario
    from monitor.io.recorder import Recorder
    from monitor.io.contract import encode_block
    from monitor.physics.simulator import simulate
    from replay.tune import alerts_for, load
    path = tmp_path / "near.mcap"  # a fault near the warning level under heavy noise: hops alternate
    sc = Scenario(screen_id="n", duration_s=300, fault_group="C", fault_health=0.85, noise_um=60, seed=4)
    with Recorder(path) as rec:
        rec.metadata("scenario", sc.metadata())
        for b in simulate(ScreenModel(), sc):
            rec.write("screens/n/centroid", b.t0, encode_block(b), b.seq)
    cfg = MonitorConfig()
    (screen,), _ = load([path], cfg)
    live = [(a.time, a.level, a.active) for a in replay([path], cfg).alerts if a.kind == "spring_fault"]
    assert live and [(a.time, a.level, a.active) for a in alerts_for(screen, cfg.alerts)] == live
    held = [d for d in screen.decisions if d[1] == "healthy" and d[4]]
    assert held and all(set(d[4]) == set("ABCD") for d in held)
    blind = Screen(screen.truth, [(*d[:4], {}) for d in screen.decisions])  # as tune was: no fitted health
    assert len(alerts_for(blind, cfg.alerts)) > len(live)  # it saw clears and re-raises the pipeline never made


# tune that cannot make monitoring worse ---------------------------------------------------------------------



def _screen(sid, group, onset, health, t_end=200.0, hop=2.0):
    """Decisions of one screen: healthy, then (from ``onset``) ``group`` at ``health``."""
    decisions = [(t, "faulty", group, health, {group: health}) if group and t >= onset else (t, "healthy", None, 1.0, {})
                 for t in (hop * k for k in range(int(t_end / hop)))]
    return Screen(Truth(sid, group, onset if group else None, t_end / 3600,
                        (onset if group else t_end) / 3600), decisions)


def test_tune_never_lowers_the_level_a_fault_reaches():
    screens = [_screen("f65", "B", 50.0, 0.65), _screen("f70", "D", 50.0, 0.695), _screen("ok", None, 0.0, 1.0)]
    t = tune(screens, MonitorConfig())
    assert t.current["levels"] == ["alarm", "alarm"]
    assert t.chosen["levels"] == ["alarm", "alarm"] and t.chosen["alarm"] >= 0.7
    traps = [r for r in t.rows if r["levels"] != ["alarm", "alarm"]]
    assert traps and all(r["alarm"] == 0.6 for r in traps)
    old = min(t.rows, key=lambda r: (-r["detection_rate"], r["false_per_screen_hour"], r["mean_delay_s"]))
    assert old in traps  # ranking by detection, false alerts and delay alone falls into it
    assert t.chosen["detected"] == 2 and t.chosen["false_alerts"] == 0


def test_tune_breaks_ties_toward_the_current_settings():
    screens = [_screen("f", "B", 50.0, 0.5), _screen("ok", None, 0.0, 1.0)]
    current = AlertSettings(warning=0.85, alarm=0.75, on_delay_s=5.0, hysteresis=0.05)
    t = tune(screens, MonitorConfig(alerts=current))
    # health 0.5 is below every threshold: only the on-delay matters; the rest stays as it was
    assert (t.chosen["warning"], t.chosen["alarm"], t.chosen["hysteresis"]) == (0.85, 0.75, 0.05)
    assert t.chosen["on_delay_s"] == 0.0 and t.config.alerts.on_delay_s == 0.0


def test_tune_refuses_without_faults_or_without_healthy_data():
    with pytest.raises(CannotTune, match="no faulty recording"):
        tune([_screen("ok", None, 0.0, 1.0)], MonitorConfig())
    with pytest.raises(CannotTune, match="no healthy data"):
        tune([_screen("f", "B", 0.0, 0.5)], MonitorConfig())


def test_tune_json_has_null_not_nan_for_an_undetected_fault():
    t = tune([_screen("f", "B", 50.0, 0.5), _screen("never", "C", 50.0, 1.0), _screen("ok", None, 0.0, 1.0)],
             MonitorConfig())
    doc = json.dumps(json_safe({"chosen": t.chosen, "rows": t.rows}), allow_nan=False)
    assert json.loads(doc)["chosen"]["delays_s"][1] is None and "NaN" not in doc
    assert "nan" not in t.config.to_toml().lower()


def test_tune_with_only_healthy_recordings_exits_1_and_writes_nothing(tmp_path):
    out, png = tmp_path / "t.toml", tmp_path / "t.png"
    healthy = [str(p) for p in sorted(RECORDINGS.glob("healthy-*.mcap"))]
    proc = subprocess.run([sys.executable, "-m", "replay", "tune", *healthy, "--out", str(out), "--png", str(png),
                           "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and "no faulty recording" in proc.stderr
    assert not out.exists() and not png.exists()


def test_tune_on_the_shipped_recordings_keeps_the_65_and_70_percent_faults_at_alarm(tmp_path):
    out, png = tmp_path / "tuned.toml", tmp_path / "tradeoff.png"
    proc = subprocess.run([sys.executable, "-m", "replay", "tune", str(RECORDINGS), "--out", str(out), "--png",
                           str(png)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    cfg = MonitorConfig.load(out)
    assert cfg.alerts.alarm != 0.6
    for name, sid in (("paper-kb65.mcap", "kb65"), ("startup-d70.mcap", "start")):
        result = replay([RECORDINGS / name], cfg)
        levels = {a.level for a in result.alerts if a.screen_id == sid and a.active and a.kind == "spring_fault"}
        assert "alarm" in levels, (name, levels)
    assert "levels reached (chosen / current): " in proc.stdout and "kb65 alarm/alarm" in proc.stdout


def test_tune_leaves_out_a_file_that_is_not_mcap_with_a_note(tmp_path):
    from replay.tune import load

    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"\x00not mcap" * 100)
    screens, notes = load([RECORDINGS / "paper-kb65.mcap", bad], MonitorConfig())
    assert len(screens) == 1 and screens[0].truth.fault_group == "B"
    assert notes == [f"{bad} is not an MCAP file; left out"]
    from monitor.errors import RecordingError

    with pytest.raises(RecordingError, match="is not an MCAP file"):  # none is: one line, as replay says it
        load([bad], MonitorConfig())
