"""The daemon keeps monitoring whatever happens to its disk, its worker or its peers.

Real subprocess daemons, real signals, a real full disk (a small tmpfs), real Zenoh on loopback.
The figures printed (``-s``) are the ones in the README.
"""

import json
import os
import re
import signal
import threading
import time

import pytest

from monitor.io.contract import encode_block, key
from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.live.publisher import PacedPublisher, stream
from monitor.live.transport import free_port, loopback
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate, simulate_fleet

from .resilience_helpers import blocks_of, fill, small_disk, status  # noqa: F401 (a fixture)
from .zenoh_helpers import Collector, client, daemon, wait_until

# solo (run alone, after the others: README, Tests): a signalled daemon finishes its file within 5 s, delivery
# resumes within 5 s, by the wall clock
pytestmark = pytest.mark.solo


MODEL = ScreenModel()
T0 = 1765000000.0


def _spring_alarm(c):
    return any(a["kind"] == "spring_fault" and a["active"] for a in c.alerts)


def _recorder_alert(active):
    return lambda c: any(a["kind"] == "recorder_failed" and a["active"] is active for a in c.alerts)


def test_full_disk_monitoring_and_alerting_go_on_and_recording_resumes(small_disk):
    filler = fill(small_disk)
    faulty = Scenario(screen_id="b65", duration_s=40, fault_group="B", fault_health=0.65, seed=1, t0=T0)
    with daemon(small_disk) as (port, proc, lines), client(port) as s:
        got = Collector(s)
        stream(s, MODEL, [faulty], speed=0)
        assert got.wait(_spring_alarm, 60) and got.wait(_recorder_alert(True), 10)
        (st,) = status(s, "b65")
        mon = st["monitor"]
        assert mon["recording"] is False and mon["recorder_errors"] >= 1 and mon["recorder_dropped"] > 0
        assert mon["worker_restarts"] == 0 and time.time() - mon["worker_last_run"] < 2
        assert st["blocks"] == 400 and st["summary"]["location"] == "B"  # every block analysed
        filler.unlink()
        freed = time.monotonic()
        stop = threading.Event()
        later = Scenario(screen_id="after", duration_s=100, seed=2, t0=T0)
        pub = threading.Thread(target=stream, args=(s, MODEL, [later]), kwargs={"speed": 4, "stop": stop})
        pub.start()
        try:
            assert got.wait(_recorder_alert(False), 30)
            print(f"full disk: recording resumed {time.monotonic() - freed:.2f} s after space was freed")
            time.sleep(1.5)
        finally:
            stop.set()
            pub.join(30)
        assert status(s, "after")[0]["monitor"]["recording"] is True
        proc.terminate()
        assert proc.wait(10) == 0
    (alert,) = [a for a in got.alerts if a["kind"] == "recorder_failed" and a["active"]]
    assert alert["screen_id"] == "_monitor" and "No space left" in alert["message"]
    assert sum("monitor.recorder: recording failed" in line for line in lines) == 1  # once, not per failure
    files = sorted(small_disk.glob("*.mcap"))
    assert blocks_of(files, "after") and RecordingReader(files[-1]).file_size > 0
    last = RecordingReader(files[-1])
    list(last)
    assert last.complete  # the file written after the disk recovered was finished by the stop


def test_kill_9_loses_at_most_2_s_and_the_file_replays(tmp_path):
    losses = []
    for run, kill_after in enumerate((5.3, 5.85)):
        rec = tmp_path / f"rec{run}"
        sc = Scenario(screen_id="k", duration_s=30, seed=9, t0=round(time.time(), 1))
        with daemon(rec) as (port, proc, _), client(port) as s:
            out, put = PacedPublisher(s, speed=1), []
            end = time.monotonic() + kill_after
            for b in simulate(MODEL, sc):
                out.put(key("screens", "k", "centroid"), b.t_end, encode_block(b))
                put.append(b.t_end)
                if time.monotonic() >= end:
                    os.kill(proc.pid, signal.SIGKILL)
                    break
            proc.wait(10)
            out.close()
        files = sorted(rec.glob("*.mcap"))
        recorded = blocks_of(files, "k")
        assert recorded == list(range(len(recorded)))  # what is there is whole and in order
        losses.append(put[-1] - (sc.t0 + len(recorded) * 0.1))
        result = replay(files)
        assert result.files[0].blocks == len(recorded) and not result.files[0].complete
        assert any("cut short" in w and "the data after" in w for w in result.warnings())
    print(f"kill -9: data lost {', '.join(f'{x:.2f}' for x in losses)} s")
    assert max(losses) <= 2.0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_with_a_backlog_finishes_the_file_within_5_s(tmp_path, sig):
    scs = [Scenario(screen_id=f"b{i}", duration_s=150, seed=i, t0=T0) for i in range(10)]  # 15,000 blocks
    payloads = [(key("screens", b.screen_id, "centroid"), encode_block(b)) for b in simulate_fleet(MODEL, scs)]
    rec = tmp_path / "rec"
    with daemon(rec) as (port, proc, lines), client(port) as s:
        with PacedPublisher(s, speed=0) as out:
            for k, p in payloads:
                out.put(k, 0.0, p)
        start = time.monotonic()
        proc.send_signal(sig)
        rc = proc.wait(10)
        took = time.monotonic() - start
    assert rc == 0 and took < 5.0
    (path,) = rec.glob("*.mcap")  # one file: nothing opened after the recorder closed
    reader = RecordingReader(path)
    n = sum(m.topic.endswith("/centroid") for m in reader)
    assert reader.complete
    m = re.search(r"stopped: (\d+) blocks received, (\d+) accepted.* (\d+) dropped \(queue full\), (\d+) not "
                  r"processed", "".join(lines))
    assert m, "".join(lines[-5:])
    received, accepted, full, left = map(int, m.groups())
    assert accepted == n and received + full + left == len(payloads)  # every block: recorded or counted
    print(f"{sig.name} with a backlog: exit after {took:.2f} s, {received} processed, {left} counted as not "
          f"processed, file complete")


def test_silent_sensor_one_stale_alert_then_recovery(tmp_path):
    first = Scenario(screen_id="q", duration_s=10, seed=5, t0=T0)
    again = Scenario(screen_id="q", duration_s=30, seed=6, t0=T0 + 60)  # a restarted sensor: seq from 0
    with daemon(tmp_path / "rec") as (port, proc, _), client(port) as s:
        got = Collector(s)
        stream(s, MODEL, [first], speed=2)
        time.sleep(15)
        before = len(got.features)
        assert status(s, "q")[0]["stale"] is True
        stream(s, MODEL, [again], speed=4)
        assert got.wait(lambda c: len(c.features) >= before + 10, 20)
        (st,) = status(s, "q")
    stale = [a for a in got.alerts if a["kind"] == "sensor_stale"]
    assert [a["active"] for a in stale] == [True, False]
    assert st["stale"] is False and st["rejected"] == {}
    assert got.features[-1]["state"] == "healthy" and got.features[-1]["time"] > T0 + 60


def test_daemon_restarted_under_a_running_publisher_delivery_resumes_within_5_s(tmp_path):
    port = free_port()
    sc = Scenario(screen_id="r", duration_s=300, seed=7, t0=round(time.time(), 1))
    stop = threading.Event()
    with daemon(tmp_path / "a", "--listen", loopback(port)) as (_, first, _), client(port) as s:
        pub = threading.Thread(target=stream, args=(s, MODEL, [sc]), kwargs={"speed": 1, "stop": stop})
        pub.start()
        try:
            assert wait_until(lambda: status(s, "r"), 10)
            first.kill()
            first.wait(10)
            time.sleep(1)
            with daemon(tmp_path / "b", "--listen", loopback(port)) as (_, second, _):
                ready = time.monotonic()
                assert wait_until(lambda: any(r["blocks"] > 0 for r in status(s, "r", timeout=1)), 15)
                resumed = time.monotonic() - ready
        finally:
            stop.set()
            pub.join(30)
    print(f"daemon restarted under a running publisher: delivery resumed {resumed:.2f} s after it was ready")
    assert resumed < 5.0


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the injected death
def test_worker_that_dies_is_restarted_and_errors_are_counted(tmp_path):
    from .zenoh_helpers import live_monitor, settle

    sc = Scenario(screen_id="w", duration_s=20, seed=3, t0=T0)
    with live_monitor(tmp_path) as (mon, s):
        tick, calls = mon._tick, []

        def faulty_tick(now):  # fault injection: the first tick raises, the second kills the thread
            calls.append(now)
            if len(calls) == 1:
                raise RuntimeError("injected")
            if len(calls) == 2:
                raise SystemExit("injected")
            tick(now)

        mon._tick = faulty_tick
        assert wait_until(lambda: mon.counters.worker_restarts == 1, 10)
        got = Collector(s)
        assert settle(mon, stream(s, MODEL, [sc], speed=0), 30) and got.wait(lambda c: len(c.features) >= 5, 20)
        (st,) = status(s, "w")
        assert wait_until(lambda: len(calls) >= 3, 5)  # it ticks again
    assert st["monitor"]["worker_restarts"] == 1 and st["monitor"]["worker_errors"] == 1
    assert st["blocks"] == 200
    assert json.loads(json.dumps(st))["monitor"]["recording"] is True
