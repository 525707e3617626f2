"""Bounds and edge values without the network: zero channels, the carrier cache, the byte-bounded
queue, the alert budget, the stale clear's time."""

import queue
import subprocess
import sys
from dataclasses import replace

import numpy as np

from monitor.dsp.demod import Demodulator
from monitor.io.contract import encode_block
from monitor.io.recorder import Recorder
from monitor.io.replay import replay
from monitor.live.alert_budget import AlertBudget
from monitor.live.ingest import EARLY_FILL, ByteQueue
from monitor.live.transport import free_port, loopback
from monitor.pipeline import Pipeline
from monitor.pipeline.sequencer import Sequencer
from monitor.records import Alert, CentroidBlock, Features

T0 = 1765000000.0


def test_six_zero_channels_are_unknown_with_a_reason(tmp_path):
    blocks = [CentroidBlock("z", k, T0 + 0.1 * k, 1000.0, np.zeros((6, 100))) for k in range(160)]
    p = Pipeline()
    features = [o for b in blocks for o in p.update(b) if isinstance(o, Features)]
    assert features and {f.state for f in features} == {"unknown"}
    assert all("no motion" in f.reason for f in features)
    with Recorder(tmp_path / "zero.mcap") as rec:
        for b in blocks:
            rec.write("screens/z/centroid", b.t0, encode_block(b), b.seq)
    result = replay([tmp_path / "zero.mcap"])
    assert result.summaries()[0]["state"] == "unknown" and len(result.features) == len(features)


def test_the_demodulator_keeps_less_than_a_segment_between_blocks():
    d = Demodulator(16.167, 1000.0, 1.0, 0.1)
    for n in range(1, 1500):
        d.update(np.zeros((6, n % 300 + 1)))
        assert d.open_z.shape[1] == d.open_d3.shape[1] == (d.k - d.acc_start) < d.seg_n
    assert d.open_z.base is None and np.allclose(d.carrier, np.exp(-1j * d.w0 * np.arange(d.seg_n)))


def test_the_queue_is_bounded_in_bytes_and_per_key():
    q = ByteQueue(8, max_bytes=1000)

    def fits(k, n):
        try:
            q.put_nowait((k, b"x" * n, 0.0))
            return True
        except queue.Full:
            return False

    assert fits("a", 200) and not fits("a", 100)  # one key: at most a quarter of the bytes
    assert fits("b", 250) and fits("c", 250) and fits("d", 250) and not fits("e", 100)  # all keys: 1000
    assert q.get_nowait()[0] == "a" and q.bytes == 750 and fits("e", 100)
    assert fits("f", 1) and fits("f", 1) and not fits("f", 1)  # and a quarter of the items



def test_a_nearly_full_queue_refuses_the_screens_shedding_would_turn_away_first():
    """Up to EARLY_FILL (half) full, a block of any rank is queued; beyond, only those ranked under
    (1 - fill) / (1 - EARLY_FILL), so the screens shed first lose their blocks first and the others stay
    whole."""
    assert EARLY_FILL == 0.5
    q = ByteQueue(100, max_bytes=1e9)

    def fits(i, rank):
        try:
            q.put_ranked((f"k{i % 8}", b"x", 0.0, "json"), lambda: rank)
            return True
        except queue.Full:
            return False

    assert all(fits(i, 0.99) for i in range(50))  # half full: still any rank
    assert fits(50, 0.95) and not fits(51, 0.99)  # 51 %: under 0.98 only
    assert all(fits(i, 0.3) for i in range(51, 75)) and not fits(75, 0.55)  # 75 %: under 0.5 only
    assert fits(75, -1.0) and q.qsize() == 76  # never shed: queued while there is room at all


def test_a_lot_the_worker_took_counts_against_the_byte_bound_until_it_is_done():
    """The daemon's worker takes a backlog at once: the payloads it holds still count, so the queue and
    the lot in hand together stay within ``max_bytes``."""
    q = ByteQueue(8, max_bytes=1000)
    for k in "abcd":
        q.put_nowait((k, b"x" * 250, 0.0, "json"))
    lot = q.take(10, timeout=0.1)
    assert [i[0] for i in lot] == list("abcd") and q.empty() and q.unfinished_tasks == 4
    try:
        q.put_nowait(("e", b"x" * 100, 0.0, "json"))
        refused = False
    except queue.Full:
        refused = True
    assert refused and q.bytes == 1000  # the lot's 1000 bytes are still in memory
    q.done(lot)
    assert q.bytes == 0 and q.unfinished_tasks == 0
    q.put_nowait(("e", b"x" * 100, 0.0, "json"))
    assert q.bytes == 100

def test_alert_chatter_is_rate_limited_and_every_published_raise_is_cleared():
    budget = AlertBudget(3)
    out = []
    for k in range(10):
        for active in (True, False):
            a = Alert("s1", float(k), "sensor_stale", "warning", active, None, None, None, "")
            if budget.allow(a):
                out.append(active)
    other = Alert("s1", 11.0, "spring_fault", "alarm", True, "B", "feed", 0.6, "")
    assert out == [True, False] * 3 and budget.suppressed == 14
    assert budget.allow(other)  # stale chatter does not mute a spring fault


def test_the_alert_budget_forgets_slots_idle_for_a_minute():
    """Sensors renamed again and again (each name a slot): the budget keeps only the last minute's."""
    now = [0.0]
    budget = AlertBudget(10, clock=lambda: now[0])
    for k in range(3000):
        now[0] = k * 0.1  # a new sensor name raised and cleared every 0.1 s for 5 min
        for active in (True, False):
            assert budget.allow(Alert("s1", now[0], "sensor_fault", "warning", active, f"n{k}", None, None, ""))
    standing = Alert("s1", now[0], "spring_fault", "alarm", True, "B", "feed", 0.6, "")
    assert budget.allow(standing)
    now[0] += 120.0
    assert budget.allow(Alert("s1", now[0], "sensor_stale", "warning", True, None, None, None, ""))
    assert len(budget._sent) == 2  # the standing spring fault and the new raise
    assert budget.allow(replace(standing, active=False))  # the standing raise's clear still goes out


def test_stale_clear_is_never_timed_before_its_raise():
    s = Sequencer("s1", 1000.0, stale_after_s=5.0)
    s.update(CentroidBlock("s1", 0, T0, 1000.0, np.zeros((6, 100))))
    (raised,) = s.mark_stale()  # a wall clock said so; the next block was only late in a queue
    adm = s.update(CentroidBlock("s1", 1, T0 + 0.1, 1000.0, np.zeros((6, 100))))
    (cleared,) = adm.alerts
    assert raised.active and not cleared.active and cleared.time >= raised.time


def test_ingest_limits_are_range_checked_in_one_line():
    for flag, value in (("--evict-after", "nan"), ("--max-queue-mb", "0")):
        proc = subprocess.run([sys.executable, "-m", "monitor", "run", "--no-record", "--listen",
                               loopback(free_port()), flag, value, "--duration", "1"],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2 and proc.stderr.strip().splitlines() == \
            [f"error: argument {flag}: must be a finite number > 0{' and <= 1048576' if flag.endswith('mb') else ''}, "
             f"got '{value}' (see python -m monitor run --help)"]
