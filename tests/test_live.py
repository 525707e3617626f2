"""End to end over real Zenoh on loopback: simulator -> monitor daemon -> alerts, features, MCAP."""

import json

import zenoh

from monitor.io.contract import encode_block, parse_block
from monitor.io.reader import RecordingReader
from monitor.live.publisher import stream
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate

from .zenoh_helpers import Collector, client, daemon, live_monitor, settle, wait_until

MODEL = ScreenModel()
T0 = 1765000000.0


def test_daemon_subprocess_faulty_and_healthy_screens_at_once(tmp_path):
    faulty = Scenario(screen_id="b65", duration_s=40, fault_group="B", fault_health=0.65, seed=1, t0=T0)
    healthy = Scenario(screen_id="ok", duration_s=40, load_drift=0.1, seed=2, t0=T0)
    with daemon(tmp_path / "rec") as (port, proc, log_lines), client(port) as s:
        got = Collector(s)
        sent = stream(s, MODEL, [faulty, healthy], speed=0)
        assert got.wait(lambda c: sum(f["screen_id"] == "ok" for f in c.features) >= 14 and
                        sum(f["screen_id"] == "b65" for f in c.features) >= 14)
        replies = [json.loads(r.ok.payload.to_bytes()) for r in s.get("screens/*/status", timeout=5)]
        proc.terminate()
        assert proc.wait(30) == 0
    spring = [a for a in got.alerts if a["kind"] == "spring_fault"]
    assert spring and all(a["screen_id"] == "b65" for a in spring)
    assert {a["location"] for a in spring} == {"B"} and {a["side"] for a in spring} == {"feed"}
    assert any(a["level"] == "alarm" and a["active"] for a in spring)
    assert 0.55 < spring[-1]["health"] < 0.75
    ok_states = {f["state"] for f in got.features if f["screen_id"] == "ok"}
    assert ok_states == {"healthy"}
    assert {r["screen_id"] for r in replies} == {"b65", "ok"}
    assert next(r for r in replies if r["screen_id"] == "b65")["summary"]["location"] == "B"
    # every block published is in the recording, and the features and alerts too
    files = sorted((tmp_path / "rec").glob("*.mcap"))
    msgs = [m for f in files for m in RecordingReader(f)]
    blocks = [parse_block(m.data) for m in msgs if m.topic.endswith("/centroid")]
    assert len(blocks) == sent == 800
    assert {(b.screen_id, b.seq) for b in blocks} == {(i, k) for i in ("b65", "ok") for k in range(400)}
    assert sum(m.topic.endswith("/features") for m in msgs) == len(got.features)
    assert sum(m.topic.endswith("/alerts") for m in msgs) == len(got.alerts)
    assert any(m.topic == "monitor/log" for m in msgs)
    assert any("b65" in line and "alert" in line.lower() for line in log_lines)


def test_step_fault_alert_fires_within_20_s_and_clears_after_repair(tmp_path):
    sc = Scenario(screen_id="s1", duration_s=110, fault_group="B", fault_health=0.65, onset_s=30,
                  clear_s=70, seed=3, t0=T0)
    alerts = []
    with live_monitor(tmp_path, on_alert=alerts.append) as (mon, s):
        assert settle(mon, stream(s, MODEL, [sc], speed=0))
    spring = [a for a in alerts if a.kind == "spring_fault"]
    first = spring[0]
    assert first.active and first.location == "B"
    assert 0 < first.time - (T0 + 30) <= 20
    assert not spring[-1].active and spring[-1].time > T0 + 70
    assert sum(a.active and a.level == "warning" for a in spring) <= 1  # no chatter


def test_bad_blocks_are_counted_and_do_not_change_results(tmp_path):
    good = Scenario(screen_id="s1", duration_s=25, fault_group="C", fault_health=0.6, seed=4, t0=T0)
    with live_monitor(tmp_path / "a") as (mon, s):
        got = Collector(s)
        assert settle(mon, stream(s, MODEL, [good], speed=0)) and got.wait(lambda c: len(c.features) >= 7)
        reference = list(got.features)

    bad = [b"not json", b'{"screen_id": "s1"}', b"[1, 2]",
           json.dumps({"screen_id": "s1", "seq": 1, "t0": T0, "fs": 1e9, **{c: [0.0] for c in
                      ("x", "y", "z", "theta_x", "theta_y", "theta_z")}}).encode(),
           json.dumps({"screen_id": "s1", "seq": 1, "t0": T0, "fs": 1000.0, "x": [1.0, 2.0], "y": [0.0],
                       "z": [0.0], "theta_x": [0.0], "theta_y": [0.0], "theta_z": [0.0]}).encode(),
           b'{"screen_id": "s1", "seq": 2, "t0": 1765000000.0, "fs": 1000.0, "x": [null], "y": [0], '
           b'"z": [0], "theta_x": [0], "theta_y": [0], "theta_z": [0]}',
           b'{"screen_id": "s1", "seq": 2, "t0": 1765000000.0, "fs": 1000.0, "x": [NaN], "y": [0], '
           b'"z": [0], "theta_x": [0], "theta_y": [0], "theta_z": [0]}']  # NaN is not JSON
    with live_monitor(tmp_path / "b") as (mon, s):
        got = Collector(s)
        # BLOCK: a burst must not be dropped by Zenoh's queue, or the counts below would be short
        pub = s.declare_publisher("screens/s1/centroid", congestion_control=zenoh.CongestionControl.BLOCK)
        blocks = list(simulate(MODEL, good))
        for i, b in enumerate(blocks):
            pub.put(encode_block(b))
            if i % 20 == 5:
                for p in bad:
                    pub.put(p)
                pub.put(encode_block(b))  # a repeat
                pub.put(encode_block(blocks[i - 1]))  # out of order
                s.put("screens/s%201/centroid", encode_block(b),  # id not allowed in the key
                      congestion_control=zenoh.CongestionControl.BLOCK)
        n = len(range(5, len(blocks), 20))  # bursts of 10 refused messages each
        assert mon.wait_idle(60) and got.wait(lambda c: len(c.features) >= len(reference))
        assert wait_until(lambda: sum(dict(mon.pipeline.rejected).values()) >= 10 * n, 30)  # the last burst too
        rejected = dict(mon.pipeline.rejected)
        pub.undeclare()
    assert rejected["bad_json"] == 3 * n and rejected["bad_seq"] == n and rejected["bad_fs"] == n
    assert rejected["bad_length"] == n and rejected["non_finite"] == n
    assert rejected["repeated_seq"] == n and rejected["out_of_order"] == n and rejected["bad_key"] == n
    assert [f["health"] for f in got.features] == [f["health"] for f in reference]
    assert [f["state"] for f in got.features] == [f["state"] for f in reference]


class _Sink:
    def __init__(self, fail: bool = False):
        self.fail, self.blocks, self.outputs, self.closed = fail, 0, [], False

    def on_block(self, topic, block, payload):
        self.blocks += 1
        if self.fail:
            raise RuntimeError("a broken view")

    def on_outputs(self, outputs):
        self.outputs.extend(outputs)
        if self.fail:
            raise RuntimeError("a broken view")

    def close(self):
        self.closed = True


def test_views_hear_every_block_and_output_and_a_broken_one_is_only_counted(tmp_path):
    sc = Scenario(screen_id="s1", duration_s=25, fault_group="B", fault_health=0.6, seed=5, t0=T0)
    good, broken, alerts = _Sink(), _Sink(fail=True), []
    with live_monitor(tmp_path, on_alert=alerts.append, sinks=[broken, good]) as (mon, s):
        assert settle(mon, stream(s, MODEL, [sc], speed=0))
        status = mon.status()
    assert good.blocks == broken.blocks == 250 and good.closed and broken.closed
    assert [o for o in good.outputs if getattr(o, "kind", None) == "spring_fault"] == alerts and alerts
    assert mon.counters.sink_errors >= 250 and status[0]["monitor"]["sink_errors"] >= 250
    assert status[0]["screen_id"] == "s1" and mon.status(["nope"]) == []
