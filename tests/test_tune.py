"""Tuning on the shipped recordings: the chosen settings, replayed, meet the tuning report."""

import json
import subprocess
import sys
from pathlib import Path

from monitor.pipeline.config import MonitorConfig
from replay.replay import replay
from replay.tune import Truth, score, truth_of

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
