"""The dashboard's cost and bounds: a fleet of hundreds, hours of hops, one snapshot for every open page.

Real pipeline outputs fed to a :class:`FleetView`; a real :class:`DashboardServer` on loopback read by
real HTTP clients (``http.client`` streaming its server-sent events).
"""

from __future__ import annotations

import http.client
import json
import threading
from dataclasses import replace

import pytest

from monitor.live.dashboard import FleetView, start_dashboard
from monitor.live.dashboard.history import MAX_RECENT, Trend
from monitor.pipeline.core import Pipeline
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.records import Alert, Features


@pytest.fixture(scope="module")
def faulty_run(model):
    """Blocks and outputs of 20 s of a screen whose group B is at 60 %."""
    p = Pipeline(model=model)
    blocks, outputs = [], []
    for b in simulate(model, Scenario(screen_id="f", duration_s=20, fault_group="B", fault_health=0.6)):
        blocks.append(b)
        outputs.append(p.update(b))
    return blocks, outputs


def _feed(view: FleetView, blocks, outputs, sid: str) -> None:
    for b, outs in zip(blocks, outputs):
        view.on_block("screens/x/centroid", replace(b, screen_id=sid), b"")
        if outs:
            view.on_outputs([replace(o, screen_id=sid) for o in outs])


def test_fleet_of_hundreds_sorted_worst_first(faulty_run):
    blocks, outputs = faulty_run
    view = FleetView()
    healthy = [[o for o in outs if isinstance(o, Features)] for outs in outputs]
    for i in range(300):  # 299 screens with only the first healthy-looking hops, one faulty screen with its alarm
        if i == 137:
            _feed(view, blocks, outputs, f"s{i:03d}")
        else:
            _feed(view, blocks[:60], [[replace(f, health=1.0, state="healthy") for f in h] for h in healthy[:60]],
                  f"s{i:03d}")
    rows = view.rows()
    assert len(rows) == 300 and rows[0]["id"] == "s137" and rows[0]["level"] == "alarm"
    assert rows[0]["location"] == "B" and rows[0]["health"] == pytest.approx(0.6, abs=0.05)
    assert all(r["level"] is None for r in rows[1:])
    detail = view.detail("s137")
    assert detail is not None and len(detail["signals"]["x"]) >= 400 and detail["ellipses"]["theta_x"]["slope"] < 0
    assert [a["level"] for a in detail["alerts"]] == ["alarm"]
    assert view.detail("nope") is None
    assert len(view.fleet()["rows"]) == 300
    # per block, the view keeps a few seconds of blocks, not the run
    assert 0 < sum(b.n for b in view._screens["s137"].tail.blocks) <= 3.2 * blocks[0].fs


def test_view_keeps_bounded_history_and_screen_cap(faulty_run):
    _, outputs = faulty_run
    f = next(o for outs in outputs for o in outs if isinstance(o, Features))
    trend = Trend()
    for i in range(12 * 3600 // 2 * 2):  # a day of 2 s hops
        trend.add((f.time + 2.0 * i, 0.9, 0.01, 0.8, 1.0))
    assert len(trend.points()) <= trend.recent_s / 2 + 1 + trend.span_s / trend.bucket_s + 2 <= MAX_RECENT + 800
    assert trend.points()[0][0] >= f.time + 2.0 * (12 * 3600 - 1) - trend.span_s - trend.bucket_s
    view = FleetView(max_screens=5)
    for i in range(8):
        view.on_outputs([replace(f, screen_id=f"s{i}")])
    assert [r["id"] for r in view.rows()] == [f"s{i}" for i in range(5)]


def test_monitor_alert_and_clear_leave_the_view_right(faulty_run):
    view = FleetView()
    raise_ = Alert("_monitor", 1.0, "recorder_failed", "alarm", True, None, None, None, "recording stopped")
    view.on_outputs([raise_])
    assert view.fleet()["monitor_alerts"][0]["message"] == "recording stopped" and view.rows() == []
    view.on_outputs([replace(raise_, active=False)])
    assert view.fleet()["monitor_alerts"] == []


def test_one_sensor_s_clear_leaves_another_sensor_s_fault_on_the_row():
    from monitor.constants import AlertKind, Level

    view = FleetView()
    left = Alert("s1", 1.0, AlertKind.SENSOR_FAULT, Level.WARNING, True, "feed-left", None, None, "dead")
    right = replace(left, location="feed-right", level=Level.ALARM)
    view.on_outputs([left, right, replace(right, time=2.0, active=False)])
    (row,) = view.rows()
    assert row["level"] == "warning" and row["alerts"] == ["sensor_fault"]


def _events(port: int, path: str, n: int, got: list[dict]) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
    conn.request("GET", path)
    resp = conn.getresponse()
    assert resp.status == 200 and resp.getheader("Content-Type") == "text/event-stream"
    while len(got) < n:
        line = resp.readline()
        if line.startswith(b"data: "):
            got.append(json.loads(line[6:]))
    conn.close()


def test_one_snapshot_for_every_open_page(faulty_run):
    """Five fleet pages open: each snapshot is built once and sent to all, not once per page."""
    blocks, outputs = faulty_run
    server = start_dashboard(("127.0.0.1", 0), period_s=0.2)
    builds = []
    fleet = server.view.fleet
    server.view.fleet = lambda: builds.append(1) or fleet()  # count the builds, the real snapshot each time
    try:
        _feed(server.view, blocks, outputs, "f")
        got: list[list[dict]] = [[] for _ in range(5)]
        readers = [threading.Thread(target=_events, args=(server.port, "/events/fleet", 4, g)) for g in got]
        for t in readers:
            t.start()
        for t in readers:
            t.join(30)
        assert all(len(g) == 4 and g[-1]["rows"][0]["id"] == "f" for g in got)
        assert len(builds) < 5 * 4
        screen: list[dict] = []
        _events(server.port, "/events/screen/f", 2, screen)
        assert screen[0]["append"] is False and len(screen[0]["trend"]) > 3
        assert screen[1]["append"] is True and len(screen[1]["trend"]) == 0  # nothing new: nothing resent
    finally:
        server.close()
