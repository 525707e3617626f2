"""Replay: the shipped recordings, determinism against a live daemon, cut-short files, outputs."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from monitor.io.reader import RecordingReader
from monitor.live.publisher import stream
from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from replay.cli import main as replay_main
from replay.replay import replay

from .zenoh_helpers import client, daemon, live_monitor, settle, wait_until

RECORDINGS = sorted((Path(__file__).parent.parent / "recordings").glob("*.mcap"))
MODEL = ScreenModel()
T0 = 1765000000.0


def _truths():
    out = {}
    for path in RECORDINGS:
        reader = RecordingReader(path)
        for _ in reader:
            pass
        out.update({m["screen_id"]: m for name, m in reader.metadata if name == "scenario"})
    return out


def test_shipped_recordings_json_gives_the_right_location():
    assert len(RECORDINGS) >= 7
    proc = subprocess.run([sys.executable, "-m", "replay", *map(str, RECORDINGS), "--json"],
                          capture_output=True, text=True, check=True)
    lines = [json.loads(line) for line in proc.stdout.splitlines()]
    kinds = [line["type"] for line in lines]
    assert kinds == sorted(kinds)  # all alerts first, then the summaries
    alerts = [line for line in lines if line["type"] == "alert"]
    assert [a["time"] for a in alerts] == sorted(a["time"] for a in alerts)
    summaries = {line["screen_id"]: line for line in lines if line["type"] == "summary"}
    truths = _truths()
    assert set(summaries) == set(truths)
    for sid, truth in truths.items():
        s = summaries[sid]
        assert set(s) >= {"type", "screen_id", "state", "location", "side", "health", "health_paper", "alerts"}
        if truth["fault_group"]:
            assert (s["state"], s["location"]) == ("faulty", truth["fault_group"]), sid
            assert s["health"] == pytest.approx(float(truth["health"]), abs=0.02)
            assert s["alerts"] >= 1
        else:
            assert s["state"] == "healthy" and s["location"] is None and s["alerts"] == 0, sid
            assert not any(a["screen_id"] == sid for a in alerts)


def test_paper_validation_cases_through_the_full_pipeline():
    """KB 65 % and KC 85 % (section 5), from the shipped recordings, both estimators."""
    result = replay([p for p in RECORDINGS if p.name.startswith("paper-")])
    s = {x["screen_id"]: x for x in result.summaries()}
    assert s["kb65"]["location"] == "B" and s["kb65"]["health"] == pytest.approx(0.65, abs=0.01)
    assert s["kc85"]["location"] == "C" and s["kc85"]["health"] == pytest.approx(0.85, abs=0.01)
    # the paper's method, on nominal load and force, lands near its own validation figures
    assert s["kb65"]["location_paper"] == "B" and s["kc85"]["location_paper"] == "C"
    assert abs(s["kb65"]["health_paper"] - 0.6612) < 0.06 and abs(s["kc85"]["health_paper"] - 0.8556) < 0.06


def test_replay_of_a_daemon_recording_reproduces_its_features_and_alerts(tmp_path):
    sc = [Scenario(screen_id="a", duration_s=50, fault_group="D", fault_health=0.6, onset_s=15, seed=7, t0=T0),
          Scenario(screen_id="b", duration_s=50, load_drift=0.1, seed=8, t0=T0)]
    with live_monitor(tmp_path) as (mon, s):
        assert settle(mon, stream(s, MODEL, sc, speed=0))
    files = mon.recorder.files
    live = [m for f in files for m in RecordingReader(f)]
    live_features = [json.loads(m.data) for m in live if m.topic.endswith("/features")]
    live_alerts = [json.loads(m.data) for m in live if m.topic.endswith("/alerts")]
    assert live_alerts and len(live_features) > 30
    result = replay(files)
    assert [f.to_dict() for f in result.features] == live_features
    assert [a.to_dict() for a in result.alerts] == live_alerts


def test_cut_short_recording_replays_up_to_the_last_chunk(tmp_path):
    src = next(p for p in RECORDINGS if p.name == "two-screens.mcap")
    cut = tmp_path / "cut.mcap"
    data = src.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    proc = subprocess.run([sys.executable, "-m", "replay", str(cut), "--json"], capture_output=True, text=True,
                          timeout=120, check=True)  # a hang would time out here
    out, err = proc.stdout, proc.stderr
    assert "cut short" in err and "could not be read" in err
    summaries = [json.loads(x) for x in out.splitlines() if '"summary"' in x]
    assert {s["screen_id"] for s in summaries} == {"s1", "s2"}
    result = replay([cut])
    assert 0 < result.files[0].blocks < 1200 and not result.files[0].complete


def test_killed_daemon_recording_replays_with_a_warning(tmp_path):
    with daemon(tmp_path / "rec") as (port, proc, _), client(port) as s:
        stream(s, MODEL, [Scenario(screen_id="k", duration_s=30, seed=9, t0=T0)], speed=10)
        time.sleep(3)  # past the recorder's 2 s flush
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    (path,) = (tmp_path / "rec").glob("*.mcap")
    result = replay([path])
    assert not result.files[0].complete
    assert result.files[0].blocks >= 200  # what was flushed before the kill
    assert any("cut short" in w for w in result.warnings())


def test_out_and_plot_outputs(tmp_path):
    src = next(p for p in RECORDINGS if p.name == "paper-kb65.mcap")
    out, plots = tmp_path / "features.mcap", tmp_path / "plots"
    assert replay_main([str(src), "--out", str(out), "--plot", str(plots), "--quiet"]) == 0
    msgs = list(RecordingReader(out))
    assert {m.topic for m in msgs} == {"screens/kb65/features", "screens/kb65/alerts", "monitor/log"}
    assert {m.schema for m in msgs if m.topic.endswith("features")} == {"vibscreen.Features"}
    names = sorted(p.name for p in plots.glob("*.png"))
    assert names == ["kb65-ellipses.png", "kb65-health.png", "kb65-signals.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in plots.glob("*.png"))


def test_publish_puts_every_recorded_block_back_on_zenoh(tmp_path):
    """... a file among them that is not MCAP skipped with a warning."""
    src = next(p for p in RECORDINGS if p.name == "paper-kc85.mcap")
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"\x89MCAP?" * 50)
    port = free_port()
    got = []
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as s:
        sub = s.declare_subscriber("screens/*/centroid", lambda x: got.append(json.loads(x.payload.to_bytes())))
        proc = subprocess.run([sys.executable, "-m", "replay", str(bad), str(src), "--publish", "--speed", "0",
                               "--connect", loopback(port)], capture_output=True, text=True, timeout=120)
        wait_until(lambda: len(got) >= 600)
        sub.undeclare()
    assert proc.returncode == 0, proc.stderr
    assert [b["seq"] for b in got] == list(range(600))
    assert f"warning: {bad} is not an MCAP file: skipped, the other recordings published" in proc.stderr


def test_not_an_mcap_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_text("hello")
    assert replay_main([str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
    assert replay_main([str(tmp_path / "missing.mcap")]) == 2


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_file_that_is_not_mcap_among_others_is_skipped_and_the_rest_replayed(tmp_path, capsys, jobs):
    """A folder's garbage file does not cost the analyst the other recordings: they are replayed, the
    report marks it, one warning names it; and tune leaves it out with a note."""
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(bytes(range(256)) * 20)
    kb, kc = (next(p for p in RECORDINGS if p.name == n) for n in ("paper-kb65.mcap", "paper-kc85.mcap"))
    assert replay_main([str(kb), str(bad), str(kc), "--quiet", "--jobs", str(jobs)]) == 0
    out, err = capsys.readouterr()
    assert f"{bad}: NOT READ (not an MCAP file), skipped" in out
    assert "kb65: FAULTY group B" in out and "kc85: FAULTY group C" in out
    assert f"warning: {bad} is not an MCAP file: skipped, the other recordings replayed" in out
    assert replay_main([str(bad), str(kb), "--json", "--quiet", "--jobs", str(jobs)]) == 0
    out, err = capsys.readouterr()
    assert [json.loads(line)["screen_id"] for line in out.splitlines() if '"summary"' in line] == ["kb65"]
    assert f"warning: {bad} is not an MCAP file" in err


def test_a_folder_is_replayed_as_its_mcap_files_by_name(tmp_path, capsys):
    """A daemon's --record-dir given as it is: its files in name order (its names are UTC times)."""
    import shutil

    folder = tmp_path / "rec"
    folder.mkdir()
    for name, src in (("b.mcap", "paper-kc85.mcap"), ("a.mcap", "paper-kb65.mcap")):
        shutil.copy(next(p for p in RECORDINGS if p.name == src), folder / name)
    (folder / "notes.txt").write_text("not a recording")
    assert replay_main([str(folder), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert out.index(f"{folder / 'a.mcap'}: 600 blocks") < out.index(f"{folder / 'b.mcap'}: 600 blocks")
    assert "notes.txt" not in out and "kb65: FAULTY group B" in out and "kc85: FAULTY group C" in out
    assert replay_main([str(folder), "--out", str(folder / "features.mcap")]) == 2  # it would be an input next time
    (tmp_path / "empty").mkdir()
    assert replay_main([str(tmp_path / "empty")]) == 2
    assert "the folder" in capsys.readouterr().err


def test_the_report_says_when_a_screen_went_unknown_after_its_verdict(tmp_path, capsys):
    """30 s of running, then the screen stopped: the summary is still the last judged verdict (the
    contract's), and the report's line says the last hop was unknown, and why."""
    from monitor.io.contract import encode_block
    from monitor.io.recorder import Recorder
    from monitor.physics.simulator import simulate
    from monitor.records import CentroidBlock

    running = list(simulate(MODEL, Scenario(screen_id="st", duration_s=30, seed=2, t0=T0)))
    stopped = [CentroidBlock("st", len(running) + k, T0 + 30 + 0.1 * k, 1000.0, np.zeros((6, 100)))
               for k in range(150)]
    with Recorder(tmp_path / "stop.mcap") as rec:
        for b in running + stopped:
            rec.write("screens/st/centroid", b.t0, encode_block(b), b.seq)
    assert replay_main([str(tmp_path / "stop.mcap"), "--jobs", "1"]) == 0
    (line,) = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("st:")]
    last = replay([tmp_path / "stop.mcap"]).features[-1]
    assert last.state == "unknown" and last.reason
    assert line.split(":")[1].strip().startswith("healthy") and f"; at the last hop unknown: {last.reason};" in line
    with Recorder(tmp_path / "still.mcap") as rec:  # never running: unknown, with the reason
        for b in stopped:
            rec.write("screens/st/centroid", b.t0, encode_block(b), b.seq)
    assert replay_main([str(tmp_path / "still.mcap"), "--jobs", "1"]) == 0
    (line,) = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip().startswith("st:")]
    assert "unknown (" in line and "no motion" in line and "not enough steady running" not in line


def _foreign(path: Path, topic: str, schema: str, sid: str = "s1") -> None:
    """Another writer's recording: CentroidBlock JSON on ``topic`` under a schema named ``schema``."""
    from mcap.writer import Writer
    from monitor.io.contract import encode_block
    from monitor.physics.simulator import simulate
    blocks = simulate(MODEL, Scenario(screen_id=sid, duration_s=20, fault_group="B", fault_health=0.6, seed=3))
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        cid = w.register_channel(topic, "json", w.register_schema(schema, "jsonschema", b"{}"))
        for i, b in enumerate(blocks):
            w.add_message(cid, int(b.t0 * 1e9), encode_block(b), int(b.t0 * 1e9), i)
        w.finish()


def test_another_writers_schema_name_is_read_and_the_monitors_own_id_is_refused(tmp_path):
    """The contract: replay reads any MCAP whose channels end in /centroid and carry CentroidBlocks,
    whoever wrote it (its schema named as that writer likes); ``_monitor`` is refused as the daemon does."""
    _foreign(tmp_path / "other.mcap", "plant/screens/s1/centroid", "CentroidBlock")
    res = replay([tmp_path / "other.mcap"])
    assert res.summaries()[0]["location"] == "B" and res.files[0].blocks == 200
    _foreign(tmp_path / "own.mcap", "screens/_monitor/centroid", "vibscreen.CentroidBlock", sid="_monitor")
    own = replay([tmp_path / "own.mcap"])
    assert own.screen_ids == [] and own.pipeline.rejected == {"bad_screen_id": 200}
    _foreign(tmp_path / "bare.mcap", "centroid", "CentroidBlock", sid="_monitor")  # no id in the topic: the payload's
    bare = replay([tmp_path / "bare.mcap"])
    assert bare.screen_ids == [] and bare.pipeline.rejected == {"bad_screen_id": 200}
