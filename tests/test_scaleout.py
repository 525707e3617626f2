"""Scale-out on Zenoh: daemons on disjoint ``--screens`` behind ``monitor router``, and failover pairs."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections import Counter

import pytest
import zenoh

from monitor.io.reader import RecordingReader
from monitor.live.failover import Failover
from monitor.live.publisher import stream
from monitor.live.transport import FAILOVER_LEASE_S, free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.pipeline.config import MonitorConfig

from .scaleout_helpers import kill_leftovers, monitor_daemon, router, statuses
from .zenoh_helpers import Collector, wait_until

# solo (run alone, after the others: README, Tests): a standby takes over within 5 s and a stalled active is
# dropped within its lease, by the wall clock
pytestmark = pytest.mark.solo


MODEL = ScreenModel()
T0 = 1765000000.0
HOP_S = MonitorConfig().pipeline.hop_s


@pytest.fixture(autouse=True)
def _no_leftovers():
    yield
    kill_leftovers()


def _recorded_features(folder) -> Counter[str]:
    """Feature messages per screen in a daemon's recording."""
    got: Counter[str] = Counter()
    for f in sorted(folder.glob("*.mcap")):
        for m in RecordingReader(f):
            if m.topic.endswith("/features"):
                got[json.loads(m.data)["screen_id"]] += 1
    return got


def test_two_daemons_on_disjoint_screens_serve_one_fleet_behind_a_router(tmp_path):
    n = int(os.environ.get("SCALEOUT_SCREENS", "20"))  # README: the run with 200
    ids = [f"{'ab'[i % 2]}-{i:03d}" for i in range(n)]
    fleet = [Scenario(screen_id=sid, duration_s=20, seed=i, t0=T0, load_drift=0.05) for i, sid in enumerate(ids)]
    with router() as endpoint:
        a = monitor_daemon(endpoint, tmp_path / "a", "--screens", "a-$*")
        b = monitor_daemon(endpoint, tmp_path / "b", "--screens", "b-$*")
        with zenoh.open(zenoh_config(connect=[endpoint])) as s:
            got = Collector(s)
            started = time.monotonic()
            sent = stream(s, MODEL, fleet, speed=0)
            assert wait_until(lambda: sorted(r["blocks"] for r in statuses(s)) == [200] * n, 60 + n)
            print(f"\n{n} screens, {sent} blocks, all analysed {time.monotonic() - started:.1f} s after the first")
            replies = statuses(s)
            one = statuses(s, "screens/b-003/status")
            cli = subprocess.run([sys.executable, "-m", "monitor", "status", "--json", "--connect", endpoint],
                                 capture_output=True, text=True, timeout=60)
            table = subprocess.run([sys.executable, "-m", "monitor", "status", "--connect", endpoint],
                                   capture_output=True, text=True, timeout=60)
            time.sleep(1.0)  # the last features on their way
            assert a.stop() == 0 and b.stop() == 0
            seen = Counter(f["screen_id"] for f in got.features)
    # one status reply per screen, from the daemon whose share it is
    assert sorted(r["screen_id"] for r in replies) == sorted(ids)
    assert all(r["monitor"]["screens"] == r["screen_id"][0] + "-$*" for r in replies)
    assert [r["screen_id"] for r in one] == ["b-003"]
    lines = [json.loads(line) for line in cli.stdout.splitlines()]
    assert cli.returncode == 0 and sorted(r["screen_id"] for r in lines) == sorted(ids)
    footer = table.stdout.splitlines()[-1]  # (screens silent since the stream ended: stale alerts)
    assert re.match(rf"{n} screens, \d+ with an active alert; 2 monitors \((a-\$\*, b-\$\*|b-\$\*, a-\$\*)\): "
                    rf"{sent} blocks received, {sent} accepted", footer), footer
    # every screen's features from exactly one daemon: each recorded its own share, all of it published
    rec_a, rec_b = _recorded_features(tmp_path / "a"), _recorded_features(tmp_path / "b")
    assert set(rec_a) == {i for i in ids if i[0] == "a"} and set(rec_b) == {i for i in ids if i[0] == "b"}
    assert seen == rec_a + rec_b and min(seen.values()) >= 4
    print(f"features: {sum(rec_a.values())} from the a- daemon, {sum(rec_b.values())} from the b- daemon, "
          f"{sum(seen.values())} seen by a subscriber, none twice")


def test_bad_screens_expression_and_router_endpoint_are_one_line(tmp_path):
    cases = [(["run", "--screens", bad, "--no-record"], "--screens") for bad in ("a/b", "x*", "a b", "")]
    cases.append((["router", "--listen", "tcp/localhost"], "--listen"))
    for args, option in cases:
        got = subprocess.run([sys.executable, "-m", "monitor", *args], capture_output=True, text=True, timeout=60)
        assert got.returncode == 2 and got.stderr.count("\n") == 1 and option in got.stderr, got.stderr


def test_failover_elects_exactly_one_active_of_daemons_started_together():
    port = free_port()
    with zenoh.open(zenoh_config(listen=[loopback(port)], mode="router")):
        sessions = [zenoh.open(zenoh_config(connect=[loopback(port)], mode="client")) for _ in range(3)]
        try:
            group = [Failover(s, "screens", "n-$*") for s in sessions]
            assert wait_until(lambda: all(f.resolved for f in group) and sum(f.active for f in group) == 1, 15)
            time.sleep(1.5)  # the tokens have met: still one
            assert sum(f.active for f in group) == 1
            first = next(f for f in group if f.active)
            first.close()  # the active one gives its token up: another takes over
            rest = [f for f in group if f is not first]
            assert wait_until(lambda: sum(f.active for f in rest) == 1, 10)
            other = Failover(sessions[0], "screens", "s-$*")  # another share: its own group, active at once
            assert wait_until(lambda: other.active, 10) and sum(f.active for f in rest) == 1
            for f in [*rest, other]:
                f.close()
        finally:
            for s in sessions:
                s.close()


def _count(got: Collector) -> int:
    return len(list(got.features))


def test_standby_takes_over_from_a_killed_active_and_a_restarted_one_stays_standby(tmp_path):
    sc = Scenario(screen_id="p-1", duration_s=46, seed=5, t0=round(time.time(), 3), load_drift=0.05)
    with router() as endpoint, zenoh.open(zenoh_config(connect=[endpoint])) as s:
        a = monitor_daemon(endpoint, tmp_path / "a", "--screens", "p-$*", "--failover")
        a.wait_for("ACTIVE")
        b = monitor_daemon(endpoint, tmp_path / "b", "--screens", "p-$*", "--failover")
        b.wait_for("standby (")
        got = Collector(s)
        done = threading.Event()
        feeding = threading.Thread(target=stream, args=(s, MODEL, [sc]), kwargs={"speed": 1.0, "stop": done},
                                   daemon=True)
        feeding.start()
        assert got.wait(lambda c: len(c.features) >= 3, 40)
        assert [r["monitor"]["role"] for r in statuses(s)] == ["active"]
        n_killed = _count(got)
        killed = time.monotonic()
        a.kill()
        b.wait_for("ACTIVE", 10)
        took = time.monotonic() - killed  # to the line seen here (polled every 0.05 s)
        assert got.wait(lambda c: len(c.features) >= n_killed + 2, 20)
        back = monitor_daemon(endpoint, tmp_path / "a2", "--screens", "p-$*", "--failover")
        back.wait_for("standby (")
        n_back = _count(got)  # a standby is warm once it has analysed a window of the screen: wait that long
        warm = int(MonitorConfig().pipeline.window_s / HOP_S) + 1
        assert got.wait(lambda c: len(c.features) >= n_back + warm, 30)
        roles = [r["monitor"]["role"] for r in statuses(s)]
        assert b.stop() == 0  # a clean stop hands over at once, after its last outputs
        back.wait_for("ACTIVE", 10)
        n_handed = _count(got)
        assert got.wait(lambda c: len(c.features) >= n_handed + 2, 20)
        times = [f["time"] for f in list(got.features)]
        done.set()
        assert back.stop() == 0
        feeding.join(10)
    assert roles == ["active"]  # the returned daemon answers nothing while standby
    gaps = [t1 - t0 for t0, t1 in zip(times, times[1:])]
    lost = max(gaps) - HOP_S  # monitoring lost: the longest pause beyond one hop, in data time
    print(f"\nthe standby was active {took:.2f} s after the kill -9; {len(times)} features over "
          f"{times[-1] - times[0]:.0f} s of data through a kill -9, a restart and a clean stop; gaps "
          f"{' '.join(f'{g:.1f}' for g in gaps)} s (hop {HOP_S:g} s): {lost:.1f} s of monitoring lost")
    assert len(times) == len(set(times))  # never two daemons publishing: no hop published twice,
    assert sum(g < HOP_S - 0.05 for g in gaps) <= 1  # nor on two hop grids (a late standby's is its own)
    assert lost <= 5.0
    assert not any("ALERT" in line for p in (a, b, back) for line in p.lines)  # a healthy screen throughout


def test_a_stalled_active_is_dropped_within_its_lease_and_steps_down_when_it_resumes(tmp_path):
    with router() as endpoint:
        a = monitor_daemon(endpoint, tmp_path / "a", "--failover", "--no-record")
        a.wait_for("ACTIVE")
        b = monitor_daemon(endpoint, tmp_path / "b", "--failover", "--no-record")
        b.wait_for("standby (")
        stalled = time.monotonic()
        a.proc.send_signal(signal.SIGSTOP)  # as a lost host: its connection open, nothing sent
        took_over = b.wait_for("ACTIVE", 8)  # Zenoh's default lease alone would take 10 s
        took = time.monotonic() - stalled
        a.proc.send_signal(signal.SIGCONT)  # back: both active until their tokens meet
        a.wait_for("became active later", 15)
        time.sleep(1.0)
        assert a.stop() == 0 and b.stop() == 0
    after = b.lines[b.lines.index(took_over):]
    assert not any("standby" in line for line in after)  # the one that served meanwhile stayed active
    print(f"\nthe standby was active {took:.2f} s after the active stalled (lease {FAILOVER_LEASE_S:g} s)")
