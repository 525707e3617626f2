"""The MCAP recorder: rotation, layout, Foxglove log lines."""

import json

from monitor.io.reader import RecordingReader
from monitor.io.recorder import Recorder
from monitor.io.rotating import RotatingRecorder
from monitor.records import Alert


def test_rotation_by_size_keeps_every_message(tmp_path):
    rec = RotatingRecorder(tmp_path, max_bytes=200_000, flush_s=0.0)
    payload = json.dumps({"screen_id": "s1", "x": list(range(2000))}).encode()
    for i in range(300):
        rec.write("screens/s1/centroid", 1765000000 + i * 0.1, payload, sequence=i)
        rec.tick()
    rec.close()
    assert len(rec.files) > 2
    seqs = [json.loads(m.data)["screen_id"] for f in rec.files for m in RecordingReader(f)]
    assert len(seqs) == 300
    assert all(RecordingReader(f).file_size > 0 for f in rec.files)


def test_alert_is_also_a_foxglove_log_line(tmp_path):
    path = tmp_path / "a.mcap"
    with Recorder(path) as rec:
        rec.write_alert("screens/s1/alerts", Alert("s1", 1765000000.25, "spring_fault", "alarm", True, "B", "feed",
                                                   0.6, "spring group B raised alarm"))
    msgs = {m.topic: m for m in RecordingReader(path)}
    log = json.loads(msgs["monitor/log"].data)
    assert msgs["monitor/log"].schema == "foxglove.Log" and msgs["screens/s1/alerts"].schema == "vibscreen.Alert"
    assert log["level"] == 4 and log["timestamp"] == {"sec": 1765000000, "nsec": 250000000}
    assert log["name"] == "s1" and "alarm" in log["message"]
