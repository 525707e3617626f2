"""The recorder on a real full disk, the cut-short warning, and the publisher's delivery counts."""

import json
import subprocess
import sys
import time

import zenoh

from monitor.io.contract import encode_block, key
from monitor.io.reader import RecordingReader
from monitor.io.recorder import Recorder
from monitor.io.rotating import RotatingRecorder
from monitor.io.replay import replay
from monitor.live.publisher import PacedPublisher
from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate

from .resilience_helpers import fill, small_disk  # noqa: F401 (a fixture)
from .zenoh_helpers import wait_for_peer, wait_until

PAYLOAD = json.dumps({"screen_id": "s1", "x": list(range(3000))}).encode()
T0 = 1765000000.0


def _write(rec, n, start=0):
    for i in range(start, start + n):
        rec.write("screens/s1/centroid", T0 + i * 0.1, PAYLOAD, sequence=i)
        rec.tick()


def test_rotating_recorder_survives_a_full_disk_and_resumes(small_disk):
    rec = RotatingRecorder(small_disk, flush_s=0.0)
    rec.BACKOFF_S = (0.2, 0.4)
    rec._backoff = 0.2
    filler = fill(small_disk)
    _write(rec, 300)  # never raises
    assert not rec.recording and rec.errors >= 1 and rec.dropped >= 1 and "No space left" in rec.last_error
    filler.unlink()
    time.sleep(0.5)
    _write(rec, 50, start=300)
    assert rec.recording
    rec.close()
    files = list(rec.files)
    rec.write("screens/s1/centroid", T0, PAYLOAD)  # after close: counted, no file opened
    assert rec.files == files and sorted(small_disk.glob("*.mcap")) == sorted(files)
    seqs = [m.log_time_ns for f in files for m in RecordingReader(f)]
    assert len(seqs) + rec.dropped == 351
    last = RecordingReader(files[-1])
    assert len(list(last)) >= 1 and last.complete


def test_cut_short_warning_says_when_the_data_ends(tmp_path):
    path = tmp_path / "cut.mcap"
    rec = Recorder(path)
    for i in range(20):
        rec.write("screens/s1/centroid", T0 + i, PAYLOAD, sequence=i)
        if i == 9:
            rec.flush()  # the second half is never written: as after kill -9
    rec._stream.close()
    (warning,) = [w for w in replay([path]).warnings() if "cut short" in w]
    assert "the data after 2025-12-06T05:46:49.0Z could not be read" in warning  # T0 + 9 s
    assert "0 bytes" not in warning


def test_publishing_to_nobody_says_so_and_exits_1():
    port = free_port()
    proc = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--duration", "2", "--speed", "0",
                           "--connect", loopback(port)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "published 20 blocks, no subscriber was listening" in proc.stderr


def test_publisher_started_before_the_subscriber_counts_what_nobody_took():
    port = free_port()
    got = []
    blocks = list(simulate(ScreenModel(), Scenario(screen_id="p", duration_s=6, seed=1, t0=T0)))
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as monitor_side, \
            zenoh.open(zenoh_config(connect=[loopback(port)])) as sensor:
        wait_for_peer(sensor)
        with PacedPublisher(sensor, speed=4) as out:
            for b in blocks:
                out.put(key("screens", "p", "centroid"), b.t_end, encode_block(b))
                if b.seq == 20:  # half way: the monitor comes up
                    sub = monitor_side.declare_subscriber("screens/*/centroid", got.append)
        delivered = out.delivery
        assert wait_until(lambda: len(got) >= delivered.matched, 5)
        sub.undeclare()
    print(f"published {delivered.describe()}; the late subscriber got {len(got)}")
    assert delivered == 60 and 20 <= delivered.unmatched <= 25
    assert abs(len(got) - delivered.matched) <= 1
    assert "60 blocks, " in delivered.describe() and "while no subscriber was listening" in delivered.describe()


def test_recorder_takes_any_contract_seq_and_refuses_an_unrecordable_time(tmp_path):
    rec = RotatingRecorder(tmp_path)
    rec.write("screens/s1/centroid", T0, PAYLOAD, sequence=2**40)  # the contract allows seq < 2**63
    rec.write("screens/s1/centroid", 2e10, PAYLOAD, sequence=1)  # beyond uint64 ns: refused, counted
    rec.write("screens/s1/centroid", T0 + 1, PAYLOAD, sequence=2**62)
    rec.close()
    assert rec.recording and rec.refused == 1 and rec.dropped == 1 and rec.errors == 0
    (path,) = rec.files
    reader = RecordingReader(path)
    assert [m.log_time_ns for m in reader] == [int(T0 * 1e9), int((T0 + 1) * 1e9)] and reader.complete
