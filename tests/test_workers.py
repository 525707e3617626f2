"""``monitor run --workers N``: one daemon command, N analysing processes behind its own Zenoh router."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections import Counter
from pathlib import Path

import pytest
import zenoh

from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.live.publisher import stream
from monitor.live.subset import canonical_screens, firsts, screen_matcher, share_chunks, share_of
from monitor.live.transport import SOCKET_FOLDER_PREFIX, free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario

from .scaleout_helpers import Proc, kill_leftovers, statuses
from .zenoh_helpers import Collector, wait_until

MODEL = ScreenModel()
T0 = 1765000000.0


@pytest.fixture(autouse=True)
def _no_leftovers():
    yield
    kill_leftovers()


def _workers(record_dir: Path, n: int = 2) -> tuple[Proc, str]:
    endpoint = loopback(free_port())
    d = Proc("run", "--listen", endpoint, "--record-dir", str(record_dir), "--summary-every", "3600",
             "--workers", str(n))
    d.wait_for(f"{n} workers monitoring", 90)
    return d, endpoint


def _children(pid: int) -> list[int]:
    """The worker processes (multiprocessing spawn children) of the daemon at ``pid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmd = (stat.parent / "cmdline").read_bytes()
        except (OSError, ValueError):
            continue
        if ppid == pid and b"multiprocessing.spawn" in cmd:
            out.append(int(stat.parent.name))
    return out


def _fleet(ids: list[str], t0: float, seconds: float = 20) -> list[Scenario]:
    return [Scenario(screen_id=sid, duration_s=seconds, seed=i, t0=t0,
                     fault_group="B" if i == 0 else None, fault_health=0.6 if i == 0 else 1.0)
            for i, sid in enumerate(ids)]


def test_two_workers_split_the_fleet_answer_once_each_and_record_what_replay_reproduces(tmp_path):
    ids = [f"w-{i:02d}" for i in range(8)]
    assert {share_of(sid, 2) for sid in ids} == {0, 1}  # both workers have screens
    d, endpoint = _workers(tmp_path)
    with zenoh.open(zenoh_config(connect=[endpoint])) as s:
        got = Collector(s)
        time.sleep(1.0)
        sent = stream(s, MODEL, _fleet(ids, T0), speed=0)
        assert wait_until(lambda: sorted(r["blocks"] for r in statuses(s)) == [200] * len(ids), 90)
        replies = statuses(s)
        commission = list(s.get("screens/w-03/commission", timeout=5))
        time.sleep(1.0)  # the last features on their way
    assert d.stop() == 0, "".join(d.lines)
    # one status reply a screen, from the worker that serves it; one commissioning answer
    assert sorted(r["screen_id"] for r in replies) == ids
    assert all(r["monitor"]["worker"] == f"{share_of(r['screen_id'], 2) + 1}/2" for r in replies)
    assert len(commission) == 1 and commission[0].ok is not None
    # every hop's features once; the faulty screen alerted at its group, no other spring alert
    per_hop = Counter((f["screen_id"], f["time"]) for f in got.features)
    assert max(per_hop.values()) == 1 and {sid for sid, _ in per_hop} == set(ids)
    raised = {(a["screen_id"], a["location"]) for a in got.alerts if a["kind"] == "spring_fault" and a["active"]}
    assert raised == {("w-00", "B")}
    # each worker recorded its own screens; the two files replayed reproduce what was published
    files = sorted(tmp_path.glob("*.mcap"), key=lambda f: f.name.rsplit("-", 1)[-1])  # by worker, not start time
    assert [f.name.rsplit("-", 1)[-1] for f in files] == ["w1of2.mcap", "w2of2.mcap"]
    blocks = [{m.topic.split("/")[1] for m in RecordingReader(f) if m.topic.endswith("/centroid")} for f in files]
    assert blocks[0].isdisjoint(blocks[1]) and blocks[0] | blocks[1] == set(ids)
    assert sum(1 for f in files for m in RecordingReader(f) if m.topic.endswith("/centroid")) == sent
    again = replay(files)
    live = sorted((f["screen_id"], f["time"], f["health"]) for f in got.features)
    assert sorted((f.screen_id, f.time, f.health) for f in again.features) == live


@pytest.mark.parametrize("screens", ["*", "**", "north-$*", "$*-1$*", "north-7", "a$*b$*", "$*-$*", "$*a$*", "$*a",
                                     "a$*b", "$*1$*-$*"])
@pytest.mark.parametrize("n", [2, 3, 7])
def test_each_screen_is_in_exactly_one_workers_subscriptions_by_zenohs_own_matching(screens, n):
    """Every id is delivered once (a subscription Zenoh matches, whose callback takes it: :func:`firsts`) by one
    worker's subscriptions, the worker share_of names, and none outside the expression."""
    ids = [f"north-{i}" for i in range(120)] + ["south-1", "a", "Z_", "x-", "north-_", "north-", "north", "-1", "x-1",
                                                "abb", "ab", "a--", "aa", "a-1-1", "1-1-", "aba", "a-a", "b", "-"]
    chunks = [share_chunks(canonical_screens(screens), (k, n)) for k in range(n)]
    matches = screen_matcher(canonical_screens(screens))
    for sid in ids:
        key = zenoh.KeyExpr(f"screens/{sid}/centroid")
        takers = [k for k in range(n) for c, keeps in zip(chunks[k], firsts(chunks[k]))
                  if zenoh.KeyExpr(f"screens/{c}/centroid").intersects(key) and (keeps is None or keeps(sid))]
        assert takers == ([share_of(sid, n)] if matches(sid) else []), (sid, chunks)
    if screens in ("*", "north-$*"):  # numbered ids spread evenly
        per = Counter(share_of(f"north-{i}", n) for i in range(120))
        assert max(per.values()) - min(per.values()) <= 120 // 10


def test_a_killed_worker_is_started_again_and_serves_its_screens(tmp_path):
    ids = [f"k-{i:02d}" for i in range(6)]
    before = set(Path(tempfile.gettempdir()).glob(SOCKET_FOLDER_PREFIX + "*"))
    d, endpoint = _workers(tmp_path)
    socket_folders = set(Path(tempfile.gettempdir()).glob(SOCKET_FOLDER_PREFIX + "*")) - before
    assert len(socket_folders) == 1
    with zenoh.open(zenoh_config(connect=[endpoint])) as s:
        stream(s, MODEL, _fleet(ids, T0, 12), speed=0)
        assert wait_until(lambda: len(statuses(s)) == len(ids), 60)
        victim = _children(d.proc.pid)
        assert len(victim) == 2
        os.kill(victim[0], signal.SIGKILL)
        d.wait_for("starting it again", 30)
        assert wait_until(lambda: len(_children(d.proc.pid)) == 2 and sum(
            "monitoring screens" in line for line in d.lines) == 3, 60)
        stream(s, MODEL, _fleet(ids, T0 + 100, 12), speed=0)  # the restarted worker's screens start afresh
        assert wait_until(lambda: sorted(r["screen_id"] for r in statuses(s)) == ids and all(
            r["blocks"] >= 120 for r in statuses(s)), 60)
        again = [pid for pid in _children(d.proc.pid) if pid not in victim]
        os.kill(again[0], signal.SIGKILL)  # it dies young, as in a crash loop: its restart waits twice as long
        d.wait_for("starting it again in 2 s", 30)
        assert wait_until(lambda: len(_children(d.proc.pid)) == 2, 30)
    workers = _children(d.proc.pid)
    d.kill()  # the parent killed: its workers stop by themselves, finishing their files
    assert wait_until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in workers), 30)
    complete = [_complete(f) for f in sorted(tmp_path.glob("*.mcap"))]
    assert complete.count(False) == 2 and True in complete  # only the SIGKILLed workers' files are cut short
    assert not any(f.exists() for f in socket_folders)  # the killed parent's socket folder removed by its workers


def _complete(path: Path) -> bool:
    reader = RecordingReader(path)
    for _ in reader:
        pass
    return reader.complete


@pytest.mark.parametrize("extra, needle", [(["--workers", "0"], "--workers"),
                                           (["--workers", "2", "--acl", "--users-file", "x"], "--acl"),
                                           (["--workers", "2", "--evict-after", "-1"], "--evict-after")])
def test_what_workers_cannot_do_is_one_line(extra, needle):
    got = subprocess.run([sys.executable, "-m", "monitor", "run", "--no-record", *extra],
                         capture_output=True, text=True, timeout=60)
    assert got.returncode == 2 and got.stderr.count("\n") == 1 and needle in got.stderr, got.stderr


def test_a_zenoh_config_with_a_password_or_acl_is_refused_with_workers_in_one_line(tmp_path):
    users = tmp_path / "users.txt"
    users.write_text("op:secret\n")
    conf = tmp_path / "auth.json5"
    conf.write_text('{transport: {auth: {usrpwd: {user: "op", password: "secret", dictionary_file: "%s"}}}}' % users)
    got = subprocess.run([sys.executable, "-m", "monitor", "run", "--no-record", "--workers", "2", "--listen",
                          loopback(free_port()), "--zenoh-config", str(conf), "--duration", "5"],
                         capture_output=True, text=True, timeout=60)  # the workers could never connect
    assert got.returncode == 2 and got.stderr.count("\n") == 1 and "transport/auth" in got.stderr, got.stderr


def test_a_port_in_use_is_one_line_naming_the_users_endpoint_only(tmp_path):
    import socket

    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        endpoint = loopback(held.getsockname()[1])
        got = subprocess.run([sys.executable, "-m", "monitor", "run", "--workers", "2", "--listen", endpoint,
                              "--record-dir", str(tmp_path / "rec")], capture_output=True, text=True, timeout=60)
    assert got.returncode == 2 and got.stderr.count("\n") == 1, got.stderr
    assert f"--listen {endpoint}: address already in use" in got.stderr and "unixsock" not in got.stderr
    assert not (tmp_path / "rec").exists()  # nothing written


async def _control_room_level(url: str, screen: str, level: str, timeout: float = 60.0) -> str:
    """Poll the OPC UA server until ``screen``'s AlertLevel is ``level``; returns its Location."""
    from asyncua import Client

    from monitor.live.opcua_space import NAMESPACE

    async with Client(url) as c:
        idx = await c.get_namespace_index(NAMESPACE)
        async with asyncio.timeout(timeout):
            while True:
                try:
                    if await c.get_node(f"ns={idx};s={screen}.AlertLevel").read_value() == level:
                        return str(await c.get_node(f"ns={idx};s={screen}.Location").read_value())
                except Exception:  # noqa: BLE001 - the node appears with the screen's first data
                    pass
                await asyncio.sleep(0.2)


def _get(port: int, path: str) -> dict:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10) as r:
        return json.loads(r.read())


def _screen_page(port: int, sid: str, done: threading.Event) -> None:
    """A screen page open on ``sid`` (its event stream read) from the screen's first data until ``done``."""
    while not done.is_set():
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/events/screen/{sid}", timeout=30) as r:
                while not done.is_set() and r.read(1024):
                    pass
        except OSError:  # 404 until the screen is seen
            time.sleep(0.2)


def test_the_views_of_a_workers_daemon_show_every_workers_screens(tmp_path):
    from .test_foxglove import _listen

    ids = ["v-00", "v-01", "v-02", "v-03"]  # the faulty v-00 and the others: both workers have some
    assert {share_of(sid, 2) for sid in ids} == {0, 1}
    http, fox, opc = free_port(), free_port(), free_port()
    endpoint = loopback(free_port())
    d = Proc("run", "--listen", endpoint, "--record-dir", str(tmp_path), "--summary-every", "3600", "--workers", "2",
             "--http", f"127.0.0.1:{http}", "--foxglove", f"127.0.0.1:{fox}", "--opcua", f"opc.tcp://127.0.0.1:{opc}")
    d.wait_for("2 workers monitoring", 90)
    fleet = [Scenario(screen_id=sid, duration_s=36, seed=i, t0=T0, fault_group="B" if i == 0 else None,
                      fault_health=0.6 if i == 0 else 1.0) for i, sid in enumerate(ids)]

    def enough(got) -> bool:
        return all(got[f"screens/{sid}/features"] for sid in ids) and any(
            a["active"] and a["kind"] == "spring_fault" for _, a in got["screens/v-00/alerts"])

    done = threading.Event()
    page = threading.Thread(target=_screen_page, args=(http, "v-01", done), daemon=True)
    page.start()
    with zenoh.open(zenoh_config(connect=[endpoint])) as s:
        time.sleep(1.0)
        sender = threading.Thread(target=stream, args=(s, MODEL, fleet), kwargs={"speed": 4.0})
        try:
            _, got = asyncio.run(_listen(f"ws://127.0.0.1:{fox}", enough, sender.start, timeout=90))
            location = asyncio.run(_control_room_level(f"opc.tcp://127.0.0.1:{opc}", "v-00", "alarm"))
        finally:
            if sender.ident is not None:
                sender.join()
        rows = {row["id"]: row for row in _get(http, "/api/fleet")["rows"]}
        signals = {sid: _get(http, f"/api/screen/{sid}")["signals"]["t"] for sid in ("v-01", "v-02")}
        done.set()
    assert d.stop() == 0, "".join(d.lines)
    # the screen page open on v-01: its every block, so the last seconds of signals; v-02 one a second
    assert len(signals["v-01"]) > 100 and signals["v-02"] == []
    # the dashboard and OPC UA: every screen, whichever worker analysed it; the faulty one at its group
    assert set(rows) == set(ids) and rows["v-00"]["location"] == "B" and location == "B"
    assert all(rows[sid]["state"] == "healthy" for sid in ids[1:])
    # Foxglove: the signals as sent, and the very features and alerts the workers recorded
    def canonical(body: object) -> str:
        return json.dumps(body, sort_keys=True)

    recorded = {(m.topic, m.log_time_ns, canonical(json.loads(m.data))) for f in tmp_path.glob("*.mcap")
                for m in RecordingReader(f) if m.topic.endswith(("/features", "/alerts"))}
    bodies = {(t, ts, canonical(b)) for t in got if t.endswith(("/features", "/alerts")) for ts, b in got[t]}
    assert bodies and bodies <= recorded
    assert all(b["screen_id"] == t.split("/")[1] and len(b["x"]) == 100
               for t in got if t.endswith("/centroid") for _, b in got[t])


class _Heard:
    """A view that keeps what it hears; ``watching``: the screens whose signals it shows."""

    def __init__(self, watching=()):
        self.watching, self.blocks, self.outputs = set(watching), [], []

    def on_block(self, topic, block, payload):
        self.blocks.append(block.screen_id)

    def on_outputs(self, outputs):
        self.outputs += outputs

    def close(self):
        pass

    def wants_every_block(self, screen_id):
        return screen_id in self.watching


def test_the_view_feed_hands_every_block_only_of_the_screens_a_view_shows():
    from monitor.io.contract import encode_block
    from monitor.live.view_feed import ViewFeed
    from monitor.physics.simulator import simulate
    from monitor.records import Features

    port = free_port()
    blocks = [b for sid in ("shown", "other") for b in simulate(MODEL, Scenario(screen_id=sid, duration_s=2, t0=T0))]
    with zenoh.open(zenoh_config(listen=[loopback(port)], mode="router")) as router, \
            zenoh.open(zenoh_config(connect=[loopback(port)])) as sensor:
        quiet, shows = _Heard(), _Heard({"shown"})
        feeds = [ViewFeed(router, "screens", [quiet]), ViewFeed(router, "screens", [shows])]
        time.sleep(1.0)
        for b in blocks:  # 20 blocks a screen, in well under a second
            sensor.put(f"screens/{b.screen_id}/centroid", encode_block(b))
        sensor.put("screens/shown/features", b"{not json")  # refused, counted, never passed on
        assert wait_until(lambda: shows.blocks.count("shown") == 20, 10)
        time.sleep(0.5)
        for f in feeds:
            f.close()
    # the others: one a second (the 20 blocks took under two seconds to send)
    assert 1 <= shows.blocks.count("other") <= 2 and all(1 <= quiet.blocks.count(s) <= 2 for s in ("shown", "other"))
    assert feeds[1].refused == 1 and not any(isinstance(o, Features) for o in shows.outputs)


def test_ctrl_c_while_the_workers_start_stops_them_without_a_traceback(tmp_path):
    d = Proc("run", "--listen", loopback(free_port()), "--no-record", "--workers", "2")
    assert wait_until(lambda: len(_children(d.proc.pid)) == 2, 60)
    time.sleep(0.5)  # the workers are importing (here they say they monitor a few seconds later)
    os.kill(d.proc.pid, signal.SIGINT)  # as Ctrl-C does: to the parent and to the workers still starting
    for pid in _children(d.proc.pid):
        with contextlib.suppress(ProcessLookupError):  # a worker may be gone already
            os.kill(pid, signal.SIGINT)
    assert d.proc.wait(60) in (0, 130)
    time.sleep(0.5)  # the pump has read the last lines
    assert not any("Traceback" in line or "KeyboardInterrupt" in line for line in d.lines), "".join(d.lines)


@pytest.mark.parametrize("screens, sid, also", [("a$*b$*", "abb", "ab"), ("$*-$*", "a--", "b-"), ("$*-1$*", "a-1-1", "x-1")])
def test_a_block_matching_two_of_its_workers_chunks_is_received_once(screens, sid, also):
    """An expression whose stem has a wildcard (``a$*b$*``): the worker of the stem's last character subscribes
    to both ``a$*b$*b`` and ``a$*b``, which ``abb`` both matches; over real Zenoh it must still get it once."""
    from .zenoh_helpers import live_monitor

    k = share_of(sid, 2)
    assert share_of(also, 2) == k
    with live_monitor(None, screens=screens, worker=(k, 2), shed=None) as (mon, s):
        s.put(f"screens/{sid}/centroid", b"{}")  # rejected: bad_screen_id (no fields)
        s.put(f"screens/{also}/centroid", b"x")  # rejected: bad_json, after every copy of the first
        assert wait_until(lambda: mon.pipeline.rejected["bad_json"] >= 1) and mon.wait_idle()
        assert mon.counters.received == 2 and mon.pipeline.rejected["bad_screen_id"] == 1
