"""Accelerometers as mounted: AccelBlocks over real Zenoh into the daemon, MCAP, replay; sensor faults."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from monitor.errors import InvalidBlock
from monitor.io.accel_codec import encode_accel_block, parse_accel_block
from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.live.publisher import stream
from monitor.physics.accelerometers import Layout, default_layout
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline.config import MonitorConfig
from monitor.pipeline.core import Pipeline

from .zenoh_helpers import Collector, live_monitor, settle

MODEL = ScreenModel()
T0 = 1765000000.0
CALIBRATED = default_layout(sensitivity_error=0.003)


def with_fault(layout: Layout, names: tuple[str, ...], fault: str, onset_s: float = 5.0, **changes) -> Layout:
    return replace(layout, sensors=tuple(replace(s, fault=fault, fault_onset_s=onset_s, **changes)
                                         if s.name in names else s for s in layout.sensors))


def test_live_accelerometers_faulty_screen_and_sensor_faults_named_recorded_and_replayed(tmp_path):
    screens = [Scenario(screen_id="b60", duration_s=35, fault_group="B", fault_health=0.6, seed=1, t0=T0,
                        accel=CALIBRATED),
               Scenario(screen_id="miswired", duration_s=35, seed=2, t0=T0,
                        accel=with_fault(CALIBRATED, ("discharge-left",), "swap:xy")),
               Scenario(screen_id="flipped", duration_s=35, seed=3, t0=T0,
                        accel=with_fault(CALIBRATED, ("feed-left",), "flip:y")),
               Scenario(screen_id="dead", duration_s=35, seed=4, t0=T0,
                        accel=with_fault(CALIBRATED, ("feed-right",), "dead"))]
    with live_monitor(tmp_path / "rec") as (mon, s):
        got = Collector(s)
        sent = stream(s, MODEL, screens, speed=0)
        assert settle(mon, sent, 120)
        # the dead sensor is named 2 s after its onset (two verdicts), then a window: a hop every 2 s from 17 s
        assert got.wait(lambda c: sum(f["screen_id"] == "dead" for f in c.features) >= 9)
    spring = [a for a in got.alerts if a["kind"] == "spring_fault" and a["active"]]
    assert {(a["screen_id"], a["location"]) for a in spring} == {("b60", "B")}  # no spring alert elsewhere
    assert 0.5 < spring[-1]["health"] < 0.7
    sensor = {(a["screen_id"], a["location"]): a for a in got.alerts if a["kind"] == "sensor_fault" and a["active"]}
    assert set(sensor) == {("miswired", "discharge-left"), ("flipped", "feed-left"), ("dead", "feed-right")}
    assert all(a["time"] - (T0 + 5.0) <= 30.0 for a in sensor.values())
    assert "feed-right" in sensor[("dead", "feed-right")]["message"]
    last = {f["screen_id"]: f for f in got.features}
    assert last["dead"]["sensors"]["feed-right"] != "ok" and last["dead"]["state"] == "healthy"
    assert last["b60"]["sensors"] == dict.fromkeys(["discharge-left", "discharge-right", "feed-left", "feed-right"], "ok")
    # the recording holds what came in (accel) and what it was fused into, and replays to the same outputs
    files = sorted((tmp_path / "rec").glob("*.mcap"))
    msgs = [m for f in files for m in RecordingReader(f)]
    assert sum(m.topic.endswith("/accel") for m in msgs) == sent == 1400
    assert {m.schema for m in msgs if m.topic.endswith("/accel")} == {"vibscreen.AccelBlock"}
    assert sum(m.topic.endswith("/fused") for m in msgs) == 1400
    result = replay(files)
    assert [a.to_dict() for a in result.alerts] == got.alerts
    assert [f.to_dict() for f in result.features] == [f for f in got.features]


def test_too_few_good_sensors_leave_the_screen_unknown_with_the_reason_and_no_spring_fault():
    p = Pipeline()
    sc = Scenario(duration_s=30, fault_group="C", fault_health=0.5, seed=5,
                  accel=with_fault(CALIBRATED, ("feed-left", "feed-right"), "dead"))
    out = [o for b in simulate(p.model, sc) for o in p.update(b)]
    alerts = [o for o in out if getattr(o, "kind", None) is not None]
    after = [o for o in out if not hasattr(o, "kind") and o.time > sc.t0 + 8]
    assert after and all(f.state == "unknown" and "six motions" in f.reason for f in after)
    assert not [a for a in alerts if a.kind == "spring_fault" and a.time > sc.t0 + 8]
    assert {a.location for a in alerts if a.kind == "sensor_fault"} == {"feed-left", "feed-right"}
    assert any(a.kind == "sensor_fault" and a.level == "alarm" for a in alerts)  # cannot be diagnosed


def test_a_rotated_sensor_is_fine_once_its_mounting_is_configured():
    rotated = replace(CALIBRATED, sensors=tuple(
        replace(s, rotation=((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))) if s.name == "feed-left" else s
        for s in CALIBRATED.sensors))
    sc = Scenario(duration_s=20, seed=6, accel=rotated)
    cfg = MonitorConfig.from_toml('[mounting."*".feed-left]\neuler_deg = [0, 0, 90]\n')
    for config, expect in ((MonitorConfig(), {"feed-left"}), (cfg, set())):
        p = Pipeline(config)
        out = [o for b in simulate(p.model, sc) for o in p.update(b)]
        assert {o.location for o in out if getattr(o, "kind", None) == "sensor_fault"} == expect
        assert p.summary("s1")["state"] == "healthy"


def test_accel_path_agrees_with_the_centroid_path_on_a_fault():
    healths = {}
    for name, layout in (("centroid", None), ("accel", default_layout())):
        p = Pipeline()
        for b in simulate(p.model, Scenario(duration_s=24, fault_group="D", fault_health=0.5, seed=7, accel=layout)):
            p.update(b)
        s = p.summary("s1")
        assert (s["state"], s["location"]) == ("faulty", "D")
        healths[name] = s["health"]
    assert abs(healths["accel"] - healths["centroid"]) < 0.01


@pytest.mark.parametrize("payload, reason", [
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0}', "bad_sensors"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a b", '
     b'"position": [0, 0, 0], "ax": [0], "ay": [0], "az": [0]}]}', "bad_sensors"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 1e9], "ax": [0], "ay": [0], "az": [0]}]}', "bad_position"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 0], "ax": [0, 1], "ay": [0], "az": [0]}]}', "bad_length"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 0], "ax": [0], "ay": [0], "az": [0]}, {"name": "a", "position": [1, 0, 0], '
     b'"ax": [0], "ay": [0], "az": [0]}]}', "bad_sensors"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 0], "ax": ["x"], "ay": [0], "az": [0]}]}', "bad_value"),
    (b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 0], "ax": ["0.5"], "ay": [0], "az": [0]}]}', "bad_value"),
    (b'{"screen_id": "true", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": [{"name": "a", '
     b'"position": [0, 0, 0], "ax": [0.5], "ay": [true], "az": [0]}]}', "bad_value"),
])
def test_bad_accel_blocks_are_refused_naming_what_is_wrong(payload, reason):
    with pytest.raises(InvalidBlock) as e:
        parse_accel_block(payload)
    assert e.value.reason == reason and "\n" not in str(e.value)



def test_the_contracts_largest_accel_block_is_taken():
    """16 sensors of 10,000 samples (a unit at 10 kHz sending 1 s blocks), every double written in full."""
    rng = np.random.default_rng(0)
    pos = [[2.2 * (-1) ** i, 0.2 + 0.1 * i, 1.5 * (-1) ** (i // 2)] for i in range(16)]
    sensors = [{"name": f"s{i}", "position": p, **{ax: (rng.normal(0, 20, 10_000) - 9.80665 * (ax == "ay")).tolist()
                                                  for ax in ("ax", "ay", "az")}} for i, p in enumerate(pos)]
    payload = json.dumps({"screen_id": "big", "seq": 0, "t0": 1765000000.0, "fs": 10000.0, "sensors": sensors}).encode()
    assert len(payload) > 8 << 20
    b = parse_accel_block(payload)
    assert b.data.shape == (16, 3, 10_000) and b.names[-1] == "s15"

def test_accel_block_round_trip_and_mixed_input_refused():
    b = next(iter(simulate(MODEL, Scenario(duration_s=0.2, accel=default_layout()))))
    c = parse_accel_block(encode_accel_block(b))
    assert c.names == b.names and np.allclose(c.data, b.data, rtol=1e-6)
    p = Pipeline()
    blocks = list(simulate(MODEL, Scenario(duration_s=0.3)))
    p.update(c)
    with pytest.raises(InvalidBlock, match="mixed_input"):
        p.update(blocks[1])


def test_simulate_accel_writes_accel_blocks_and_the_truth(tmp_path):
    layout = tmp_path / "layout.toml"
    layout.write_text('sensitivity_error = 0.02\n' + "".join(
        f'[[sensor]]\nname = "{n}"\nposition = [{x}, 0.2, {z}]\n' for n, x, z in
        (("fl", 2.2, 1.5), ("fr", 2.2, -1.5), ("dl", -2.2, 1.5))) + 'fault = "dead"\nfault_onset_s = 1\n')
    out = tmp_path / "a.mcap"
    subprocess.run([sys.executable, "-m", "monitor", "simulate", "--accel", str(layout), "--duration", "2",
                    "--out", str(out)], check=True, capture_output=True)
    r = RecordingReader(out)
    msgs = list(r)
    assert {m.topic for m in msgs} == {"screens/s1/accel"} and len(msgs) == 20
    truth = json.loads(dict(r.metadata)["scenario"]["accel_truth"])
    assert [s["fault"] for s in truth["sensors"]] == ["", "", "dead"]
    assert all(abs(v - 1) <= 0.02 for s in truth["sensors"] for v in s["sensitivity"])
    bad = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--accel", str(out), "--out",
                          str(tmp_path / "b.mcap")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("error: --accel") and len(bad.stderr.splitlines()) == 1


def test_example_gateway_publishes_a_csv_capture_the_monitor_analyses(tmp_path):
    from pathlib import Path

    sc = Scenario(duration_s=26, fault_group="A", fault_health=0.6, seed=8, accel=default_layout())
    blocks = list(simulate(MODEL, sc))
    data = np.concatenate([b.data for b in blocks], axis=2)  # (4, 3, n)
    names = blocks[0].names
    header = [f"{n}.{ax}" for n in names for ax in ("ax", "ay", "az")]
    rows = data.reshape(12, -1).T
    (tmp_path / "cap.csv").write_text("t," + ",".join(header) + "\n" + "\n".join(
        f"{i / 1000:.3f}," + ",".join(f"{v:.6g}" for v in r) for i, r in enumerate(rows)) + "\n")
    (tmp_path / "layout.toml").write_text("".join(
        f'[[sensor]]\nname = "{n}"\nposition = {list(p)}\n' for n, p in zip(names, blocks[0].positions.tolist())))
    gateway = Path(__file__).parent.parent / "examples" / "daq_gateway.py"
    with live_monitor(tmp_path / "rec") as (mon, s):
        got = Collector(s)
        run = subprocess.run([sys.executable, str(gateway), str(tmp_path / "cap.csv"), "--layout",
                              str(tmp_path / "layout.toml"), "--fs", "1000", "--screen", "gw", "--speed", "0",
                              "--connect", mon.endpoint], capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, run.stderr
        assert got.wait(lambda c: any(a["screen_id"] == "gw" and a["kind"] == "spring_fault" for a in c.alerts))
    assert [a["location"] for a in got.alerts if a["kind"] == "spring_fault"][:1] == ["A"]
    bad = subprocess.run([sys.executable, str(gateway), str(tmp_path / "cap.csv"), "--layout",
                          str(tmp_path / "layout.toml")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr == "error: a CSV capture needs --fs\n"


def test_a_y_axis_reading_high_is_blamed_not_its_neighbour_and_the_fault_still_found():
    layout = replace(CALIBRATED, sensors=tuple(replace(s, sensitivity=(1.0, 1.15, 1.0)) if s.name == "feed-left"
                                               else s for s in CALIBRATED.sensors))
    p = Pipeline()
    out = [o for b in simulate(p.model, Scenario(duration_s=30, fault_group="B", fault_health=0.7, seed=9,
                                                 accel=layout)) for o in p.update(b)]
    assert {o.location for o in out if getattr(o, "kind", None) == "sensor_fault"} == {"feed-left"}
    s = p.summary("s1")
    assert (s["state"], s["location"]) == ("faulty", "B") and s["alerts"] == 2  # the sensor's and the spring's


def test_dropped_packets_and_a_noisy_start_raise_no_sensor_fault():
    p = Pipeline()
    blocks = list(simulate(p.model, Scenario(duration_s=30, ramp_s=10.0, seed=10,
                                             accel=replace(CALIBRATED, noise=0.2))))
    for i, b in enumerate(blocks):
        if i % 70 == 69:  # one packet of feed-left lost every 7 s
            keep = [k for k, n in enumerate(b.names) if n != "feed-left"]
            b = replace(b, names=tuple(b.names[k] for k in keep), positions=b.positions[keep], data=b.data[keep])
        for o in p.update(b):
            assert getattr(o, "kind", None) != "sensor_fault", o
    assert p.summary("s1")["state"] == "healthy"


def test_the_alert_budget_keeps_each_sensors_raise_and_clear():
    from monitor.live.alert_budget import AlertBudget
    from monitor.records import Alert

    b = AlertBudget(10)
    alerts = [Alert("s1", 1.0, "sensor_fault", "warning", up, name, None, None, "")
              for up in (True, False) for name in ("feed-left", "discharge-right")]
    assert [b.allow(a) for a in alerts] == [True, True, True, True]


def test_a_sensor_renamed_on_the_unit_is_forgotten_and_its_alert_cleared():
    p = Pipeline()
    renamed = {"feed-left": "fl-new"}
    out = []
    for b in simulate(p.model, Scenario(duration_s=80, seed=11, accel=CALIBRATED)):
        if b.t0 >= 1765000010.0:  # from 10 s on, the unit calls feed-left fl-new
            b = replace(b, names=tuple(renamed.get(n, n) for n in b.names))
        out += [o for o in p.update(b) if getattr(o, "kind", None) == "sensor_fault"]
    assert [(a.location, a.active) for a in out] == [("feed-left", True), ("feed-left", False)]
    assert out[1].time >= 1765000010.0 + 60.0 and "forgotten" in out[1].message  # a minute after it vanished
    assert p.snapshot("s1").active_alerts == () and "feed-left" not in p.snapshot("s1").latest.sensors


def test_sensors_re_surveyed_are_taken_after_a_run_of_blocks_not_refused_for_ever():
    """The contract keeps positions fixed, so a moved one is refused; but the same moved layout in 20 blocks
    in a row is a re-survey (a unit's configuration corrected): taken, and the analysis goes on."""
    from monitor.records import AccelBlock, Features
    p = Pipeline()
    blocks = list(simulate(MODEL, Scenario(duration_s=40, fault_group="B", fault_health=0.65, seed=4,
                                           accel=default_layout())))
    moved = [b if i < 100 else AccelBlock(b.screen_id, b.seq, b.t0, b.fs, b.names, b.positions + [0.005, 0, 0], b.data)
             for i, b in enumerate(blocks)]
    refused, feats = 0, []
    for b in moved:
        try:
            feats += [o for o in p.update(b) if isinstance(o, Features)]
        except InvalidBlock as exc:
            assert exc.reason == "bad_position"
            refused += 1
    assert refused == 19  # then taken
    late = [f for f in feats if f.time > blocks[140].t0]
    assert late and late[-1].state == "faulty" and late[-1].location == "B"
    flip = [AccelBlock(b.screen_id, b.seq, b.t0, b.fs, b.names, b.positions + [0.01 * (i % 2), 0, 0], b.data)
            for i, b in enumerate(blocks[:60])]  # moving to and fro is never taken
    q, refused = Pipeline(), 0
    for b in flip:
        try:
            q.update(b)
        except InvalidBlock:
            refused += 1
    assert refused == 30  # every moved one
