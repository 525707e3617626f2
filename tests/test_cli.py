"""The command line as a user runs it: live simulate over Zenoh, fleet files, evaluate, bench."""

import json
import subprocess
import sys
import time

import zenoh

from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.pipeline.config import MonitorConfig

from .zenoh_helpers import live_monitor, settle, wait_for_peer, wait_until


def test_simulate_publishes_a_fleet_over_zenoh(tmp_path):
    fleet = tmp_path / "fleet.toml"
    fleet.write_text('[defaults]\nduration_s = 3\nnoise_um = 5\n[[screen]]\nscreen_id = "a"\nfault = "B:0.5"\n'
                     '[[screen]]\nscreen_id = "b"\nload_drift = 0.1\n')
    port = free_port()
    got = []
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as s:
        sub = s.declare_subscriber("screens/*/centroid", lambda x: got.append(json.loads(x.payload.to_bytes())))
        proc = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--fleet", str(fleet), "--speed", "0",
                               "--connect", loopback(port)], capture_output=True, text=True, timeout=120)
        wait_until(lambda: len(got) >= 60)
        sub.undeclare()
    assert proc.returncode == 0, proc.stderr
    assert sorted((b["screen_id"], b["seq"]) for b in got) == [(i, k) for i in "ab" for k in range(30)]


def test_simulate_paces_in_real_time():
    port = free_port()
    got = []
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as s:
        s.declare_subscriber("screens/*/centroid", lambda x: got.append(time.monotonic()))
        subprocess.run([sys.executable, "-m", "monitor", "simulate", "--duration", "2", "--speed", "2",
                        "--connect", loopback(port)], capture_output=True, timeout=60, check=True)
    assert len(got) == 20 and got[-1] - got[0] > 0.8  # 2 s of data at 2x: about a second


def test_status_queries_and_stale_sensor(tmp_path):
    from monitor.diagnosis.alerts import AlertSettings
    from monitor.live.publisher import stream
    from monitor.physics.model import ScreenModel
    from monitor.physics.scenario import Scenario

    cfg = MonitorConfig(alerts=AlertSettings(stale_after_s=1.5))
    alerts = []
    with live_monitor(None, cfg, alerts.append) as (mon, s):
        assert settle(mon, stream(s, ScreenModel(), [Scenario(screen_id="q", duration_s=12, seed=1)], speed=0), 30)
        replies = list(s.get("screens/q/status", timeout=5))
        time.sleep(3.5)  # the sensor is now silent
    status = json.loads(replies[0].ok.payload.to_bytes())
    assert status["screen_id"] == "q" and status["blocks"] == 120 and status["latest"]["state"] == "healthy"
    assert status["monitor"]["accepted"] == 120 and status["monitor"]["published"]["features"] >= 1
    stale = [a for a in alerts if a.kind == "sensor_stale"]
    assert len(stale) == 1 and stale[0].active


def test_evaluate_quick_json():
    out = subprocess.run([sys.executable, "-m", "monitor", "evaluate", "--quick", "--json"], capture_output=True,
                         text=True, timeout=600, check=True).stdout
    r = json.loads(out)
    o = r["overall"]
    assert o["model_location_accuracy"] == 1.0 and o["model_false_alarms"] == 0
    assert o["model_health_mae_pp"] < 1.5
    assert o["paper_health_mae_pp"] > o["model_health_mae_pp"]  # the paper's Eq. 13 under load/force changes


def test_bench_prints_figures():
    out = subprocess.run([sys.executable, "-m", "monitor", "bench", "--seconds", "5", "--screens", "2"],
                         capture_output=True, text=True, timeout=600, check=True).stdout
    assert "x real time" in out and "% of a core per screen" in out
    assert "protobuf vs json:" in out and "x faster by wall time" in out
    assert "batched (50 a screen)" in out and "the same outputs" in out and "filterpy KalmanFilter" in out
    assert "4 accelerometers (12 channels)" in out and "6 accelerometers (18 channels)" in out
    assert "4, sensitivity_tolerance = 0" in out and "the default costs" in out
    assert "x the centroid blocks'" in out and "daemon on accelerometers: 2 screens x 5 s" in out


def test_zenoh_config_file_is_used(tmp_path):
    port = free_port()
    f = tmp_path / "zenoh.json5"
    f.write_text('{ mode: "peer", listen: { endpoints: ["%s"] }, scouting: { multicast: { enabled: false } } }'
                 % loopback(port))
    with zenoh.open(zenoh_config(config_file=f)) as a, zenoh.open(zenoh_config(connect=[loopback(port)])) as b:
        wait_for_peer(b)
        got = []
        a.declare_subscriber("t/x", lambda s: got.append(s.payload.to_bytes()))
        time.sleep(0.3)
        b.put("t/x", b"hello")
        assert wait_until(lambda: got == [b"hello"])
