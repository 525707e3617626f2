"""Fault injection on a live monitor (real Zenoh on loopback): malformed and hostile payloads, values
at the contract's edges, spoofed clocks, many screen ids, and the bounds on memory."""

import json
import random
import threading
import time

import zenoh

from monitor.constants import CHANNELS
from monitor.io.contract import encode_block, parse_block
from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.live.publisher import stream
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.diagnosis.alerts import AlertSettings
from monitor.pipeline import Pipeline
from monitor.pipeline.config import MonitorConfig
from monitor.pipeline.sequencer import RESYNC_BLOCKS
from monitor.records import Alert, CentroidBlock, Features

from .zenoh_helpers import Collector, live_monitor, settle, wait_until

MODEL = ScreenModel()
T0 = 1765000000.0
BLOCK = zenoh.CongestionControl.BLOCK


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def _offline(blocks):
    """The reference: the same payloads through a pipeline of their own, no network."""
    p = Pipeline()
    out = [o for b in blocks for o in p.update(parse_block(encode_block(b)))]
    return p, [o.to_dict() for o in out if isinstance(o, Alert)], [o.to_dict() for o in out if isinstance(o, Features)]


def _block_json(**fields) -> bytes:
    base = {"screen_id": "s1", "seq": 1, "t0": T0, "fs": 1000.0, **{c: [0.0] * 10 for c in CHANNELS}}
    return json.dumps({**base, **fields}).encode()


def _malformed(rng: random.Random, good: bytes, i: int) -> tuple[str, bytes]:
    """One of many kinds of bad payload, on the legitimate key or a hostile one."""
    kind = i % 12
    if kind == 0:
        return "screens/s1/centroid", rng.randbytes(rng.randint(0, 300))
    if kind == 1:
        return "screens/s1/centroid", good[: rng.randint(0, len(good) - 1)]  # truncated JSON
    if kind == 2:
        return "screens/s1/centroid", _block_json(**{c: [0.5] * 10001 for c in CHANNELS})  # too many samples
    if kind == 3:
        return "screens/s1/centroid", b"[" * 5000 + b"]" * 5000  # deep nesting
    if kind == 4:
        return "screens/s1/centroid", good.replace(b"[", b"[NaN, ", 1)
    if kind == 5:
        return "screens/s1/centroid", _block_json(x=[[[[1.0]]]] * 10)
    if kind == 6:
        return "screens/s1/centroid", _block_json(seq=rng.choice(["1", -1, 2**63, 1.5, None, True]))
    if kind == 7:
        return "screens/s1/centroid", _block_json(t0=rng.choice(["now", -1, 2e10, 1e300, 1.0, False]))
    if kind == 8:
        return "screens/s1/centroid", _block_json(fs=rng.choice([0, -1000, 1e9, "1000", None]))
    if kind == 9:
        return f"screens/evil{i}/centroid", _block_json(screen_id="../../etc/passwd")  # hostile ids
    if kind == 10:
        return f"screens/{'x' * 65}/centroid", _block_json(screen_id="x" * 65)
    return "screens/s1/centroid", _block_json(**{"__proto__": {"a": 1}, "x": {"0": 1.0}})  # hostile keys


def test_ten_thousand_malformed_payloads_change_nothing_and_memory_stays_bounded(tmp_path):
    sc = Scenario(screen_id="s1", duration_s=40, fault_group="C", fault_health=0.6, seed=21, t0=T0)
    blocks = list(simulate(MODEL, sc))
    ref, ref_alerts, ref_features = _offline(blocks)
    rng = random.Random(5)
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        pub = s.declare_publisher("screens/s1/centroid", congestion_control=BLOCK)
        huge = b'{"screen_id": "s1", "x": [' + b"1.0," * (5 << 20) + b"1.0]}"  # 20 MB
        rss0 = _rss_mb()
        n_bad, n_huge, per_block = 0, 0, -(-10_000 // len(blocks))
        for i, b in enumerate(blocks):
            good = encode_block(b)
            pub.put(good)
            for _ in range(per_block):
                if n_bad < 10_000:
                    k, payload = _malformed(rng, good, n_bad)
                    s.put(k, payload, congestion_control=BLOCK)
                    n_bad += 1
            if i % 100 == 50:
                pub.put(huge)
                n_huge += 1
            if i == 99:  # after the first 20 MB payload: Zenoh's buffers have grown to size
                assert mon.wait_idle(60)
                rss_warm = _rss_mb()
        assert settle(mon, len(blocks) + n_bad + n_huge)
        assert got.wait(lambda c: len(c.features) >= len(ref_features), 30)
        rss1 = _rss_mb()
        rejected = dict(mon.pipeline.rejected)
        summary = mon.pipeline.summary("s1")
        screens = mon.pipeline.screen_ids
        pub.undeclare()
    print(f"RSS {rss0:.0f} MB, {rss_warm:.0f} MB after a quarter of the stream, {rss1:.0f} MB at the end "
          f"({n_bad} malformed payloads, {n_huge} of 20 MB, in the test process with both Zenoh sessions)")
    assert n_bad == 10_000 and n_huge == 4 and sum(rejected.values()) == 10_000 + 4
    assert rejected["too_large"] == 4 and rejected["bad_t0"] > 0 and rejected["bad_seq"] > 0
    assert screens == ("s1",)
    assert [a for a in got.alerts] == ref_alerts and ref_alerts  # the screen's alerts unchanged
    assert summary == ref.summary("s1") and summary["location"] == "C"
    assert [f["health"] for f in got.features] == [f["health"] for f in ref_features]
    assert rss1 - rss0 < 150 and rss1 - rss_warm < 40, (rss0, rss_warm, rss1)  # no growth with the count


def test_t0_and_seq_at_the_contract_edges(tmp_path):
    """t0 beyond 2100 is refused at the door; seq up to 2^63 - 1 is analysed and recorded."""
    sc = Scenario(screen_id="big", duration_s=16, seed=22, t0=T0)
    blocks = list(simulate(MODEL, sc))
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        pub = s.declare_publisher("screens/big/centroid", congestion_control=BLOCK)
        for t0 in (2e10, 1e300):
            s.put("screens/x/centroid", _block_json(screen_id="x", t0=t0), congestion_control=BLOCK)
        s.put("screens/x/centroid", _block_json(screen_id="x", seq=2**63), congestion_control=BLOCK)
        for b in blocks:
            b.seq += 2**40  # beyond MCAP's uint32 sequence field
            pub.put(encode_block(b))
        assert settle(mon, 3 + len(blocks)) and got.wait(lambda c: len(c.features) >= 2, 20)
        rejected = dict(mon.pipeline.rejected)
        pub.undeclare()
    assert rejected == {"bad_t0": 2, "bad_seq": 1}
    assert mon.counters.worker_errors == 0 and "x" not in mon.pipeline
    files = mon.recorder.files
    recorded = [parse_block(m.data) for f in files for m in RecordingReader(f) if m.topic.endswith("/centroid")]
    assert [b.seq for b in recorded] == [2**40 + k for k in range(len(blocks))]
    result = replay(files)
    assert len(result.features) == len(got.features) >= 2 and result.files[0].complete


def test_far_future_spoofed_blocks_do_not_push_a_screens_timeline(tmp_path):
    now = time.time()
    sc = Scenario(screen_id="s1", duration_s=30, fault_group="B", fault_health=0.6, seed=23, t0=now - 60)
    blocks = list(simulate(MODEL, sc))
    ref, ref_alerts, ref_features = _offline(blocks)
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        pub = s.declare_publisher("screens/s1/centroid", congestion_control=BLOCK)
        for i, b in enumerate(blocks):
            pub.put(encode_block(b))
            if i % 10 == 0:  # a spoofer: one block a second, two days ahead
                spoof = CentroidBlock("s1", b.seq + 1, now + 2 * 86400 + i, 1000.0, b.data)
                pub.put(encode_block(spoof))
        assert settle(mon, len(blocks) + len(range(0, len(blocks), 10))) and got.wait(lambda c: len(c.features) >= len(ref_features), 20)
        rejected = dict(mon.pipeline.rejected)
        pub.undeclare()
    assert rejected == {"future_t0": len(range(0, len(blocks), 10))}
    assert got.alerts == ref_alerts and any(a["level"] == "alarm" for a in ref_alerts)
    assert not any(a["kind"] == "sensor_stale" for a in got.alerts)


def test_a_backlog_raises_no_false_sensor_stale(tmp_path):
    """Blocks that wait in a backlog longer than stale_after_s are late, not missing."""
    sc = Scenario(screen_id="s1", duration_s=8, seed=28, t0=T0)
    alerts = []
    cfg = MonitorConfig(alerts=AlertSettings(stale_after_s=1.0))
    with live_monitor(tmp_path, cfg, alerts.append) as (mon, s):
        real = threading.Thread(target=stream, args=(s, MODEL, [sc]), kwargs={"speed": 1})
        real.start()
        time.sleep(2)
        with mon._lock:  # the worker stalls for 2.5 s (as on a long fit or a slow disk): a backlog
            time.sleep(2.5)
        real.join()
        assert settle(mon, 80, 30)
    assert mon.pipeline.snapshot("s1").blocks == 80
    assert [a for a in alerts if a.kind == "sensor_stale" and a.time < T0 + 8] == []


def test_publisher_restart_resync_replays_as_it_ran_live(tmp_path):
    """A sensor restarted with its clock behind: the blocks that counted toward the resync are
    recorded on <prefix>/<id>/rejected, so replay of the recording resyncs where the daemon did."""
    first = Scenario(screen_id="r", duration_s=30, fault_group="A", fault_health=0.6, seed=24, t0=T0)
    again = Scenario(screen_id="r", duration_s=30, fault_group="A", fault_health=0.6, seed=25, t0=T0 + 12)
    with live_monitor(tmp_path) as (mon, s):
        sent = stream(s, MODEL, [first], speed=0)
        sent += stream(s, MODEL, [again], speed=0)  # seq from 0, t0 18 s behind the accepted data
        assert settle(mon, sent)
        live_rejected = dict(mon.pipeline.rejected)
    files = mon.recorder.files
    msgs = [m for f in files for m in RecordingReader(f)]
    live_features = [json.loads(m.data) for m in msgs if m.topic.endswith("/features")]
    assert live_rejected == {"out_of_order": RESYNC_BLOCKS - 1}
    assert sum(m.topic == "screens/r/rejected" for m in msgs) == RESYNC_BLOCKS - 1
    result = replay(files)
    assert dict(result.pipeline.rejected) == live_rejected
    assert [f.to_dict() for f in result.features] == live_features
    assert max(f["time"] for f in live_features) > T0 + 40  # the restarted stream was analysed


def test_three_thousand_ids_then_a_real_screen_after_eviction(tmp_path):
    tiny = {c: [0.0] for c in CHANNELS}
    sc = Scenario(screen_id="real", duration_s=14, seed=26, t0=T0)
    with live_monitor(tmp_path, evict_after_s=4.0) as (mon, s):
        start = time.monotonic()
        for i in range(3000):
            s.put(f"screens/id{i}/centroid", json.dumps({"screen_id": f"id{i}", "seq": 0, "t0": T0, "fs": 1000.0,
                                                        **tiny}).encode(), congestion_control=BLOCK)
        s.put("screens/real/centroid", _block_json(screen_id="real", seq=0, t0=T0 - 100), congestion_control=BLOCK)
        assert settle(mon, 3001)
        refused = mon.pipeline.rejected["too_many_screens"]
        full, early, took = len(mon.pipeline.screen_ids), mon.pipeline.evicted, time.monotonic() - start
        assert wait_until(lambda: mon.pipeline.evicted >= 2000, 10)  # idle 4 s: forgotten
        assert settle(mon, 3001 + stream(s, MODEL, [sc], speed=0))
    print(f"3000 ids in {took:.1f} s")
    # the cap refuses new ids only, and counts them (on a slow machine the first ids may already have
    # been evicted, idle for 4 s, before the last arrived: their slots went to later ids)
    assert full <= 2000 and refused >= 1 and full + early + refused == 3001
    assert "real" in mon.pipeline and mon.pipeline.snapshot("real").blocks == 140
    assert mon.pipeline.snapshot("real").latest is not None


def test_a_flood_on_one_key_does_not_blind_another_screen(tmp_path):
    sc = Scenario(screen_id="s1", duration_s=14, fault_group="B", fault_health=0.6, seed=27, t0=T0)
    _, _, ref_features = _offline(list(simulate(MODEL, sc)))
    heavy = _block_json(screen_id="evil", **{c: [0.5] * 9999 + [None] for c in CHANNELS})  # costly to refuse
    # a queue small enough for the flood to overflow its key's quarter of it, and large enough for the real
    # screen's 140 blocks to fit in theirs: a worker slowed by a loaded machine can fall behind the real
    # screen by all of them (with 400, a quarter is 100, and on a busy CI machine 14 of its blocks were its own
    # overflow, not the flood's doing)
    with live_monitor(tmp_path, queue_size=600) as (mon, s):
        got = Collector(s)
        real = threading.Thread(target=stream, args=(s, MODEL, [sc]), kwargs={"speed": 7})  # 2 s
        evil = s.declare_publisher("screens/evil/centroid", congestion_control=BLOCK)
        real.start()
        while real.is_alive():
            evil.put(heavy)
            time.sleep(0)  # let the other threads have the GIL; otherwise as fast as it goes
        assert mon.wait_idle(60) and got.wait(lambda c: len(c.features) >= len(ref_features), 20)
        evil.undeclare()
    flood = mon.pipeline.rejected["non_finite"] + mon.counters.dropped_queue_full
    assert flood > 2 * 140  # (dropped when it overflows its share of the queue, as the machine allows)
    assert mon.pipeline.snapshot("s1").blocks == 140
    assert [f["health"] for f in got.features] == [f["health"] for f in ref_features]
