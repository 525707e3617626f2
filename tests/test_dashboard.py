"""The web dashboard (``monitor run --http``, ``replay --http``) in a real browser against a real daemon.

The daemon is ``python -m monitor run`` as a subprocess on loopback (Zenoh and HTTP on free ports);
the simulator streams into it over a real Zenoh session; headless Chromium (Debian's) loads the pages.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from monitor.live.publisher import stream
from monitor.live.transport import free_port
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.pipeline.config import MonitorConfig
from tests.browser_helpers import COUNT_COLOUR, Page, browser  # noqa: F401 - browser is a fixture
from tests.zenoh_helpers import client, daemon

ROOT = Path(__file__).parent.parent
# screen.js's colours: the health series (and x, θx), y and θy, the last window's ellipse (and z, θz)
HEALTH_BLUE, Y_GREEN, NOW_RED = (20, 87, 168), (30, 123, 52), (210, 82, 27)
CHARTS_DRAWN = """() => window.VS_CHARTS && VS_CHARTS.trend.data[1].filter((v) => v !== null).length >= 5
  && VS_CHARTS.lin.data[0].length > 100 && VS_CHARTS.rot.data[3].length > 100"""


def _run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def _get(url: str) -> tuple[int, dict[str, str], bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()


def test_live_fleet_alarm_and_screen_charts(browser, tmp_path):  # noqa: F811
    """Three screens stream into the daemon; the fleet page lists them, the faulty one turns to alarm
    (worst first) within the window, the on-delay and a few seconds of its onset; its screen page draws."""
    http = free_port()
    cfg = MonitorConfig()
    onset, t0 = 12.0, round(time.time(), 3)
    screens = [Scenario(screen_id="feeder-1", duration_s=56, onset_s=onset, fault_group="B", fault_health=0.6,
                        seed=1, t0=t0),
               Scenario(screen_id="feeder-2", duration_s=56, seed=2, t0=t0, load_drift=0.1),
               Scenario(screen_id="feeder-3", duration_s=56, seed=3, t0=t0, mass=1.1)]
    with daemon(tmp_path / "rec", "--http", f"127.0.0.1:{http}") as (port, proc, lines):
        assert any(f"dashboard: http://127.0.0.1:{http}/" in line for line in lines)
        tab = Page(browser)
        tab.page.goto(f"http://127.0.0.1:{http}/")
        with client(port) as s:
            pub = threading.Thread(target=stream, args=(s, ScreenModel(), screens), kwargs={"speed": 2.5})
            pub.start()
            try:
                tab.page.wait_for_function("() => document.querySelectorAll('#fleet tbody tr').length === 3",
                                          timeout=30_000)
                alarm = 'tr[data-screen="feeder-1"][data-level="alarm"]'
                tab.page.wait_for_selector(alarm, timeout=40_000)  # no reload: the page updates itself
                seen_at = float(tab.page.get_attribute(alarm, "data-last"))
                assert seen_at - (t0 + onset) <= cfg.pipeline.window_s + cfg.alerts.on_delay_s + 5.0
                order = tab.page.eval_on_selector_all("#fleet tbody tr", "rows => rows.map(r => r.dataset.screen)")
                levels = tab.page.eval_on_selector_all("#fleet tbody tr", "rows => rows.map(r => r.dataset.level)")
                assert order[0] == "feeder-1" and levels == ["alarm", "none", "none"]
                assert "B (feed)" in tab.page.inner_text('tr[data-screen="feeder-1"]')
                tab.shot("fleet")
                _check_screen_page(tab, http)
                phone = Page(browser, 390, 844)
                phone.page.goto(f"http://127.0.0.1:{http}/")
                phone.page.wait_for_selector(alarm)
                phone.shot("fleet-phone")
                phone.close()
                assert not phone.errors
            finally:
                pub.join()
        assert not tab.errors, tab.errors


def _check_screen_page(tab: Page, http: int) -> None:
    tab.page.click('tr[data-screen="feeder-1"] a')
    tab.page.wait_for_url("**/screen?id=feeder-1")
    tab.page.wait_for_function(CHARTS_DRAWN, timeout=20_000)
    n0 = tab.page.evaluate("VS_CHARTS.trend.data[0].length")
    tab.page.wait_for_function(f"() => VS_CHARTS.trend.data[0].length > {n0}", timeout=20_000)  # live, no reload
    assert tab.page.evaluate(COUNT_COLOUR, ["#trend canvas", list(HEALTH_BLUE)]) > 100
    assert tab.page.evaluate(COUNT_COLOUR, ["#signals-lin canvas", list(Y_GREEN)]) > 100
    assert tab.page.evaluate(COUNT_COLOUR, ["#signals-rot canvas", list(NOW_RED)]) > 100
    assert tab.page.evaluate(COUNT_COLOUR, ["#ellipse-theta_x", list(NOW_RED)]) > 100
    assert "alarm" in tab.page.inner_text("#alerts") and "spring group B" in tab.page.inner_text("#alerts")
    assert "long-axis slope" in tab.page.inner_text("#cap-theta_y")
    assert "Eq. 13" in tab.page.inner_text("#cards")
    tab.shot("screen")


def test_replay_serves_the_recording(browser, tmp_path):  # noqa: F811
    """``replay FILE --http``: the report first, then the pages until Ctrl-C; read-only, escaped, 404s."""
    http = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "replay", "recordings/two-screens.mcap", "--http",
                             f"127.0.0.1:{http}"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:
            if "until Ctrl-C" in line:
                break
        base = f"http://127.0.0.1:{http}"
        status, headers, body = _get(base + "/api/fleet")
        doc = json.loads(body)
        assert status == 200 and doc["live"] is False
        assert [(r["id"], r["level"], r["location"]) for r in doc["rows"]] == [("s2", "alarm", "C"), ("s1", None, None)]
        assert "default-src 'self'" in headers["Content-Security-Policy"]
        assert _get(base + "/api/screen/nope")[0] == 404 and _get(base + "/api/screen/%3Cb%3E")[0] == 404
        assert _get(base + "/static/../server.py")[0] in (403, 404)
        req = urllib.request.Request(base + "/api/fleet", data=b"{}", method="POST")
        with pytest.raises(urllib.error.HTTPError) as no:
            urllib.request.urlopen(req, timeout=10)
        assert no.value.code == 405
        tab = Page(browser)
        tab.page.goto(base + "/screen?id=s2")
        tab.page.wait_for_function(CHARTS_DRAWN, timeout=20_000)
        assert tab.page.evaluate(COUNT_COLOUR, ["#trend canvas", list(HEALTH_BLUE)]) > 100
        tab.shot("replay-screen")
        assert not tab.errors, tab.errors
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "s2: FAULTY group C" in out


@pytest.mark.parametrize("value", ["8080", "127.0.0.1:0", "127.0.0.1:99999", "example.com:80", "127.0.0.1:x",
                                   "127.0.0.1:²", "::1:8080"])
def test_bad_http_address_is_one_line(value):
    r = _run("-m", "monitor", "run", "--http", value, "--no-record", "--duration", "1")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "argument --http: must be HOST:PORT" in r.stderr


def test_http_port_in_use_is_one_line(tmp_path):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = _run("-m", "monitor", "run", "--http", f"127.0.0.1:{port}", "--listen", f"tcp/127.0.0.1:{free_port()}",
                 "--no-record", "--duration", "1")
        rp = _run("-m", "replay", "recordings/paper-kb65.mcap", "--http", f"127.0.0.1:{port}")
    for res in (r, rp):
        assert res.returncode == 2, res.stderr
        assert res.stderr.strip().splitlines()[-1] == f"error: --http 127.0.0.1:{port}: cannot listen there " \
                                                      "(Address already in use)"


def test_text_from_data_is_shown_as_text(browser, model):  # noqa: F811
    """An alert message and a reason full of markup appear literally; no element is made of them."""
    from dataclasses import replace

    from monitor.live.dashboard import start_dashboard
    from monitor.pipeline.core import Pipeline
    from monitor.physics.simulator import simulate
    from monitor.records import Alert, Features

    hostile = '<img src=x onerror="document.title=1"><script>document.title=2</script>'
    server = start_dashboard(("127.0.0.1", 0))
    try:
        p = Pipeline(model=model)
        for b in simulate(model, Scenario(screen_id="h", duration_s=24)):
            server.on_block("screens/h/centroid", b, b"")
            outs = p.update(b)
            server.on_outputs([replace(o, reason=hostile) if isinstance(o, Features) else o for o in outs])
        server.on_outputs([Alert("h", b.t_end, "spring_fault", "warning", True, "A", "feed", 0.85, hostile)])
        tab = Page(browser)
        tab.page.goto(f"{server.url}screen?id=h")
        tab.page.wait_for_function(CHARTS_DRAWN, timeout=20_000)
        assert hostile in tab.page.inner_text("#alerts") and hostile in tab.page.inner_text("#cards")
        assert tab.page.query_selector("main img") is None and tab.page.query_selector("main script") is None
        assert tab.page.title() == "h · vibscreen"
        tab.page.goto(server.url)
        tab.page.wait_for_selector('tr[data-screen="h"][data-level="warning"]')
        assert not tab.errors, tab.errors
    finally:
        server.close()


def test_fleet_page_of_300_screens(browser, model):  # noqa: F811
    """Hundreds of screens on one page: every row there, the faulty ones first, no console error."""
    from dataclasses import replace

    from monitor.live.dashboard import start_dashboard
    from monitor.pipeline.core import Pipeline
    from monitor.physics.simulator import simulate

    runs = {}
    for name, sc in (("ok", Scenario(duration_s=24)), ("bad", Scenario(duration_s=24, fault_group="C",
                                                                        fault_health=0.5))):
        p = Pipeline(model=model)
        runs[name] = [(b, p.update(b)) for b in simulate(model, sc)]
    server = start_dashboard(("127.0.0.1", 0))
    try:
        for i in range(300):
            sid = f"screen-{i:03d}"
            for b, outs in runs["bad" if i % 100 == 42 else "ok"]:
                server.on_block("screens/x/centroid", replace(b, screen_id=sid), b"")
                server.on_outputs([replace(o, screen_id=sid) for o in outs])
        tab = Page(browser)
        tab.page.goto(server.url)
        tab.page.wait_for_function("() => document.querySelectorAll('#fleet tbody tr').length === 300")
        order = tab.page.eval_on_selector_all("#fleet tbody tr", "rows => rows.map(r => r.dataset.screen)")
        assert order[:3] == ["screen-042", "screen-142", "screen-242"] and len(set(order)) == 300
        assert "3 in alarm" in tab.page.inner_text("#summary")
        assert not tab.errors, tab.errors
    finally:
        server.close()
