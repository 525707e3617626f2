"""Hostile and broken AccelBlocks over real Zenoh into a running monitor: refused with a reason, bounded."""

import json
from dataclasses import replace

import numpy as np
from zenoh import CongestionControl

from monitor.io.accel_codec import encode_accel_block
from monitor.io.contract import encode_block
from monitor.physics.accelerometers import default_layout
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.diagnosis.alerts import AlertSettings
from monitor.pipeline.accel import AccelFrontEnd
from monitor.pipeline.config import MonitorConfig
from monitor.pipeline.core import Pipeline
from monitor.errors import InvalidBlock
from monitor.records import AccelBlock, Features

from .zenoh_helpers import Collector, live_monitor, settle, wait_until

BLOCK = CongestionControl.BLOCK
MODEL = ScreenModel()
T0 = 1765000000.0
CORNERS = np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5], [-2.2, 0.2, -1.5]])


def _renaming(n):
    """``n`` blocks of a unit that gives two of its four sensors new names in every block."""
    rng = np.random.default_rng(3)
    return [AccelBlock("ren", i, T0 + 0.1 * i, 1000.0, ("keep-a", "keep-b", f"n{i}", f"m{i}"), CORNERS,
                       rng.normal(0, 1, (4, 3, 100))) for i in range(n)]


def test_a_unit_renaming_its_sensors_every_block_is_refused_past_32_names():
    p, refused = Pipeline(), 0
    for b in _renaming(40):
        try:
            p.update(b)
        except InvalidBlock as exc:
            refused += exc.reason == "bad_sensors"
    assert refused == 40 - 15  # 2 + 2 x 15 = 32 names, then every block refused


def test_a_unit_renaming_its_sensors_is_refused_live_and_another_screen_goes_on(tmp_path):
    """Over Zenoh: past 32 names the renaming screen's blocks are ``bad_sensors``, its alerts name at most
    32 sensors, and a centroid screen beside it keeps every hop."""
    good = list(simulate(MODEL, Scenario(screen_id="ok", duration_s=24, seed=4, t0=T0)))
    offline = _offline(good)
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        for b, hostile in zip(good, _renaming(len(good))):
            s.put("screens/ok/centroid", encode_block(b), congestion_control=BLOCK)
            s.put("screens/ren/accel", encode_accel_block(hostile), congestion_control=BLOCK)
        assert got.wait(lambda c: len([f for f in c.features if f["screen_id"] == "ok"]) >= len(offline), 30)
        assert settle(mon, 2 * len(good), 30)
        (ren,) = mon.status(["ren"])
        raised = {a["location"] for a in got.alerts if a["screen_id"] == "ren" and a["active"]}
        ok_features = [f for f in got.features if f["screen_id"] == "ok"]
    # a block lost on the way brings no names, so one more may come in before the refusals start
    assert len(good) - 20 <= ren["rejected"].get("bad_sensors", 0) <= len(good) - 15
    assert 0 < len(raised) <= 32 and len(ren["active_alerts"]) <= 32  # each name's alert, up to 32 names
    assert [f["time"] for f in ok_features] == [f.time for f in offline] and offline  # every hop of the good screen


def test_a_renamed_sensor_once_forgotten_leaves_no_trace_in_the_features(tmp_path):
    """feed-left becomes fl-new: a minute later feed-left is gone from ``sensors`` and ``sensor_disagreement``."""
    blocks = [replace(b, names=tuple("fl-new" if n == "feed-left" and b.t0 >= T0 + 5 else n for n in b.names))
              for b in simulate(MODEL, Scenario(screen_id="a1", duration_s=75, seed=11, t0=T0,
                                                accel=default_layout(sensitivity_error=0.003)))]
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        pub = s.declare_publisher("screens/a1/accel", congestion_control=BLOCK)
        for b in blocks:
            pub.put(encode_accel_block(b))
        assert got.wait(lambda c: any(a["location"] == "feed-left" and not a["active"] for a in c.alerts), 60)
        assert settle(mon, len(blocks), 30)
        last = got.features[-1]
        pub.undeclare()
    assert sorted(last["sensors"]) == ["discharge-left", "discharge-right", "feed-right", "fl-new"]
    assert sorted(last["sensor_disagreement"]) == sorted(last["sensors"])


def test_a_renamed_sensor_once_forgotten_leaves_nothing_in_the_fusion():
    """feed-left becomes fl-new: once feed-left is forgotten, the fusion keeps nothing of it either."""
    front, forgotten = None, []
    for b in simulate(MODEL, Scenario(screen_id="a1", duration_s=70, seed=11, t0=T0,
                                      accel=default_layout(sensitivity_error=0.003))):
        b = replace(b, names=tuple("fl-new" if n == "feed-left" and b.t0 >= T0 + 5 else n for n in b.names))
        front = front or AccelFrontEnd("a1", b.fs, MonitorConfig())
        forgotten += [a.location for a in front.update(b).alerts if not a.active and "forgotten" in a.message]
    assert forgotten == ["feed-left"] and "feed-left" not in front.known
    assert set(front.fusion.geometry.positions) == set(front.fusion._state) == set(front.fusion._hf_state) == front.known


def _offline(blocks):
    p = Pipeline()
    return [o for b in blocks for o in p.update(b) if isinstance(o, Features)]


def test_blocks_on_the_monitors_own_id_are_refused_and_never_make_a_screen(tmp_path):
    """``_monitor`` carries the monitor's own alerts: a sensor's blocks there are ``bad_screen_id``, so no
    features, no ``sensor_stale`` and no status appear under it."""
    blocks = list(simulate(MODEL, Scenario(screen_id="_monitor", duration_s=14, seed=5, t0=T0)))
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        for b in blocks:
            s.put("screens/_monitor/centroid", encode_block(b), congestion_control=BLOCK)
            s.put("screens/ok/centroid", encode_block(replace(b, screen_id="ok")), congestion_control=BLOCK)
        assert settle(mon, 2 * len(blocks), 30) and got.wait(lambda c: len(c.features) >= 1, 30)
        replies = [r.ok for r in s.get("screens/_monitor/status", timeout=5.0)]
        rejected, screens = dict(mon.pipeline.rejected), mon.pipeline.screen_ids
        features = list(got.features)
    assert rejected == {"bad_screen_id": len(blocks)} and screens == ("ok",) and replies == []
    assert {f["screen_id"] for f in features} == {"ok"}


def test_screens_forgotten_after_a_churn_of_ids_leave_no_publishers_behind(tmp_path):
    """Rounds of new ids, each silent until evicted: their ``sensor_stale`` goes out, then the screens and
    their publishers go; a screen that keeps streaming keeps its own."""
    tiny = {c: [0.0] for c in ("x", "y", "z", "theta_x", "theta_y", "theta_z")}
    cfg = MonitorConfig(alerts=AlertSettings(stale_after_s=0.3))
    with live_monitor(tmp_path, config=cfg, evict_after_s=2.0) as (mon, s):
        got = Collector(s)
        for r in range(2):
            for i in range(40):
                sid = f"r{r}x{i}"
                s.put(f"screens/{sid}/centroid", json.dumps({"screen_id": sid, "seq": 0, "t0": T0, "fs": 1000.0,
                                                            **tiny}).encode(), congestion_control=BLOCK)
            assert got.wait(lambda c: len({a["screen_id"] for a in c.alerts if a["screen_id"].startswith(f"r{r}x")})
                            == 40, 20)  # each screen's stale alert published
            assert wait_until(lambda: mon.pipeline.evicted >= 40 * (r + 1), 20)
        assert wait_until(lambda: len(mon.outlets) == 0, 5)
    assert not mon.pipeline.screen_ids
