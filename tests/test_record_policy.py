"""Recording that keeps up: raw blocks of a subset of screens (``--record-raw``), the others' only around
their alerts (the ring of monitor/io/raw_policy.py), over a real daemon on loopback Zenoh and real MCAP."""

import json
import subprocess
import sys

import pytest

from monitor.io.codec import encode, leaf_of
from monitor.io.contract import parse_block
from monitor.io.raw_policy import RawRing
from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.io.rotating import RotatingRecorder
from monitor.live.publisher import stream
from monitor.physics.accelerometers import default_layout
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.records import Alert
from replay.report import warnings_of

from .zenoh_helpers import Collector, client, daemon, live_monitor, settle, wait_until

MODEL = ScreenModel()
T0 = 1765000000.0
RING_S = 20.0


def msg(sid: str, t0: float, size: int = 3, leaf: str = "centroid"):
    return (f"screens/{sid}/{leaf}", t0, b"x" * size, int(t0 * 10), "json")


def test_the_ring_drops_the_oldest_blocks_of_all_screens_first_and_counts_them():
    ring = RawRing(lambda sid: False, ring_s=60.0, screen_bytes=100, total_bytes=10)
    for t in (1.0, 2.0):
        assert not ring.route(msg("old", t))
    for t in (3.0, 4.0, 5.0):
        assert not ring.route(msg("new", t))
    assert ring.held_bytes <= 10 and ring.dropped == 2  # both of old's: older than any of new's
    assert ring.on_alert("old", 5.0) == [] and [m[1] for m in ring.on_alert("new", 5.0)] == [3.0, 4.0, 5.0]


def test_out_of_order_blocks_are_held_and_written_in_the_order_they_came():
    ring = RawRing(lambda sid: False, ring_s=10.0)
    order = [msg("s", 5.0), msg("s", 6.0), msg("s", 2.0, leaf="rejected"), msg("s", 7.0, leaf="accel"),
             msg("s", 7.0, leaf="fused")]
    assert not any(ring.route(m) for m in order)
    assert ring.route(msg("s", 7.0, leaf="features"))
    assert ring.on_alert("s", 7.0) == order


def test_a_rotating_recorder_writes_the_held_blocks_before_the_alert_and_names_its_policy(tmp_path):
    ring = RawRing(lambda sid: sid == "keep", ring_s=RING_S, label="keep")
    rec = RotatingRecorder(tmp_path, raw=ring)
    blocks = list(simulate(MODEL, Scenario(screen_id="s1", duration_s=60, seed=1, t0=T0)))
    for b in blocks:
        rec.write(f"screens/{b.screen_id}/centroid", b.t0, encode(b), b.seq)
    alert = Alert("s1", blocks[-1].t_end, "sensor_stale", "warning", True, None, None, None, "silent")
    rec.write_alert("screens/s1/alerts", alert)
    rec.close()
    (path,) = rec.files
    reader = RecordingReader(path)
    msgs = list(reader)
    assert reader.metadata == [("raw_policy", {"continuous": "keep", "ring_s": "20"})]
    assert [m.topic.rsplit("/", 1)[-1] for m in msgs][-3:] == ["centroid", "alerts", "log"]
    held = [parse_block(m.data) for m in msgs if m.topic.endswith("/centroid")]
    assert [b.seq for b in held] == [b.seq for b in blocks if b.t0 >= blocks[-1].t0 - RING_S]
    assert [m.log_time_ns for m in msgs if m.topic.endswith("/centroid")] == [round(b.t0 * 1e9) for b in held]


def raw_of(msgs, sid: str) -> list:
    return [parse_block(m.data) for m in msgs if m.topic == f"screens/{sid}/centroid"]


def test_record_raw_subset_keeps_the_faulty_screens_raw_blocks_around_its_alert_and_replay_raises_it(tmp_path):
    healthy = [Scenario(screen_id=f"north-{i}", duration_s=80, seed=i, t0=T0) for i in (1, 2)]
    faulty = Scenario(screen_id="south-f", duration_s=80, fault_group="B", fault_health=0.6, onset_s=30, seed=3,
                      t0=T0)
    with daemon(tmp_path / "rec", "--record-raw", "north-$*", "--ring-s", f"{RING_S:g}") as (port, proc, _), \
            client(port) as s:
        got = Collector(s)
        assert stream(s, MODEL, [*healthy, faulty], speed=0) == 2400
        assert got.wait(lambda c: {f["screen_id"] for f in c.features if f["time"] >= T0 + 78} >=
                        {"north-1", "north-2", "south-f"})
        (reply,) = [json.loads(r.ok.payload.to_bytes()) for r in s.get("screens/south-f/status", timeout=5)]
        proc.terminate()
        assert proc.wait(30) == 0
    ring = reply["monitor"]["raw_ring"]
    assert ring["continuous"] == "north-$*" and ring["flushed"] > 0 and ring["dropped"] == 0
    files = sorted((tmp_path / "rec").glob("*.mcap"))
    readers = [RecordingReader(f) for f in files]
    msgs = [m for r in readers for m in r]
    assert all(("raw_policy", {"continuous": "north-$*", "ring_s": "20"}) in r.metadata for r in readers)
    # features and alerts of every screen, as published; every raw block of the subset
    assert sum(m.topic.endswith("/features") for m in msgs) == len(got.features)
    assert {m.topic.split("/")[1] for m in msgs if m.topic.endswith("/features")} == {"north-1", "north-2", "south-f"}
    assert [json.loads(m.data) for m in msgs if m.topic.endswith("/alerts")] == got.alerts
    for sid in ("north-1", "north-2"):
        assert [b.seq for b in raw_of(msgs, sid)] == list(range(800))
    # the faulty screen's: from RING_S before its first alert to RING_S after its last, nothing else
    spring = [a for a in got.alerts if a["kind"] == "spring_fault"]
    assert spring and spring[0]["active"] and {a["screen_id"] for a in got.alerts} == {"south-f"}
    raw = raw_of(msgs, "south-f")
    seqs = [b.seq for b in raw]
    assert seqs == list(range(seqs[0], seqs[-1] + 1)) and 0 < seqs[0] and seqs[-1] < 799
    assert abs(raw[0].t0 - (got.alerts[0]["time"] - RING_S)) <= 0.2
    assert abs(raw[-1].t0 - (got.alerts[-1]["time"] + RING_S)) <= 0.2
    # replaying that stretch raises the same alert, and replay says whose raw blocks are partial
    result = replay(files)
    again = [a for a in result.alerts if a.screen_id == "south-f" and a.kind == "spring_fault" and a.active]
    assert again and again[0].location == spring[0]["location"] and again[0].level == spring[0]["level"]
    (line,) = [w for w in warnings_of(result) if "partial" in w]
    assert "south-f" in line and "north-" not in line.split("are partial")[0]
    out = subprocess.run([sys.executable, "-m", "replay", *map(str, files), "--quiet"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0 and line in out.stdout


def live_raw(tmp_path, **options) -> tuple[list, int, dict]:
    """An accel screen, a centroid screen and one out-of-order block through a live monitor; what it recorded."""
    screens = [Scenario(screen_id="acc", duration_s=12, seed=1, t0=T0, accel=default_layout(sensitivity_error=0.003)),
               Scenario(screen_id="cen", duration_s=12, seed=2, t0=T0)]
    with live_monitor(tmp_path, **options) as (mon, s):
        sent = stream(s, MODEL, screens, speed=0)
        late = next(iter(simulate(MODEL, screens[1])))  # seq 0 again, long after: out of order
        s.put(f"screens/cen/{leaf_of(late)}", encode(late))
        assert settle(mon, sent + 1) and mon.pipeline.rejected["out_of_order"] == 1
        status = mon.status(["cen"])[0]["monitor"]
    readers = [RecordingReader(f) for f in sorted(tmp_path.glob("*.mcap"))]
    return [(m.topic, m.log_time_ns, m.data) for r in readers for m in r], sent, {
        "metadata": [md for r in readers for md in r.metadata], "raw_ring": status["raw_ring"]}


def test_by_default_every_raw_block_is_recorded_and_none_records_none_without_an_alert(tmp_path):
    msgs, sent, info = live_raw(tmp_path / "all")
    leaves = [t.rsplit("/", 1)[-1] for t, _, _ in msgs]
    assert leaves.count("accel") + leaves.count("centroid") == sent == 240
    assert leaves.count("fused") == leaves.count("accel") == 120 and leaves.count("rejected") == 1
    assert info == {"metadata": [], "raw_ring": None}  # nothing new in the file: as before --record-raw
    msgs, sent, info = live_raw(tmp_path / "none", record_raw="none")
    leaves = [t.rsplit("/", 1)[-1] for t, _, _ in msgs]
    assert not {"accel", "centroid", "fused", "rejected"} & set(leaves) and leaves.count("features") > 0
    assert info["metadata"] == [("raw_policy", {"continuous": "none", "ring_s": "60"})]
    assert info["raw_ring"]["held_bytes"] > 0 and info["raw_ring"]["flushed"] == 0


@pytest.mark.parametrize("args, says", [
    (["--ring-s", "-1"], "argument --ring-s: must be a finite number >= 0, got '-1'"),
    (["--record-raw", "a b"], "argument --record-raw: a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's "
                              "wildcards *, $* or **, or none; got 'a b'"),
    (["--ring-mb", "0"], "argument --ring-mb: must be a finite number > 0 and <= 1048576, got '0'"),
])
def test_bad_raw_recording_options_are_one_line_errors(args, says):
    out = subprocess.run([sys.executable, "-m", "monitor", "run", *args, "--duration", "1"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and says in out.stderr

