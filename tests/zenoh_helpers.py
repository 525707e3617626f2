"""Real Zenoh sessions on loopback for the tests (explicit endpoints, multicast scouting off)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

import zenoh

from monitor.io.codec import parse
from monitor.io.reader import RecordingReader
from monitor.live.subset import key_screen
from monitor.live.transport import free_port, loopback, zenoh_config

T = TypeVar("T")


def wait_until(predicate, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


def settle(mon, sent: int, timeout: float = 60.0) -> bool:
    """Whether the in-process daemon ``mon`` took all ``sent`` payloads (or dropped them on a full queue) and
    analysed them, within ``timeout``: an empty queue is not enough, the last puts may still be on their way
    over loopback (a CI run read the recording while the last 30 of 160 blocks were)."""
    counted = lambda: mon.counters.received + mon.counters.dropped_queue_full >= sent  # noqa: E731
    return wait_until(counted, timeout) and mon.wait_idle(timeout)


def quiesce(mon, collector: "Collector", quiet_s: float = 2.0, timeout: float = 60.0) -> bool:
    """Whether, within ``timeout``, the in-process daemon ``mon`` is idle and neither it received a payload nor
    ``collector`` a message for ``quiet_s``: what a test must wait for when it cannot count what was put (load
    publishers whose blocks the daemon sheds or drops), before it counts what came out (the last blocks and
    features may still be on their way over loopback)."""
    end = time.monotonic() + timeout

    def seen() -> tuple[int, int, int]:
        return mon.counters.received, len(collector.features), len(collector.alerts)

    while time.monotonic() < end:
        before = seen()
        time.sleep(quiet_s)
        if mon.wait_idle(max(0.0, end - time.monotonic())) and seen() == before:
            return True
    return False


Runs = dict[str, list[tuple[float, float]]]


def recorded(record_dir: Path, screen_ids: set[str], also: Sequence[tuple[str, bytes, float, str]] = ()
             ) -> tuple[Runs, Runs, dict[str, list[float]]]:
    """Per screen of ``screen_ids``, from the MCAP recording a daemon made in ``record_dir`` (it records every block
    it takes, and its features): the unbroken runs (first t0, last t_end, UNIX s) of its CentroidBlocks; the same
    with the queued items ``also`` (key, payload, arrival, encoding: blocks the daemon refused, to count as sent);
    and its features' times. The blocks neither recorded nor in ``also`` (lost on the way) are the gaps; each
    restarts the screen's analysis."""
    spans: dict[str, list[tuple[float, float]]] = {sid: [] for sid in screen_ids}
    features: dict[str, list[float]] = {sid: [] for sid in screen_ids}
    for path in sorted(Path(record_dir).glob("*.mcap")):
        for m in RecordingReader(path):
            leaf, sid = m.topic.rsplit("/", 1)[-1], key_screen(m.topic)
            if sid in spans and leaf == "centroid":
                b = parse("centroid", m.data, m.encoding)
                spans[sid].append((b.t0, b.t_end))
            elif sid in features and leaf == "features":
                features[sid].append(json.loads(m.data)["time"])
    sent = {sid: list(v) for sid, v in spans.items()}
    for key, payload, _, encoding in also:
        sid = key_screen(key)
        if sid in sent:
            b = parse("centroid", payload, encoding)
            sent[sid].append((b.t0, b.t_end))
    return ({sid: unbroken(v) for sid, v in spans.items()}, {sid: unbroken(v) for sid, v in sent.items()}, features)


def unbroken(spans: list[tuple[float, float]], tol: float = 1e-3) -> list[tuple[float, float]]:
    """The unbroken runs of blocks spanning ``spans`` (t0, t_end): blocks that meet or overlap join.

    >>> unbroken([(0.2, 0.3), (0.0, 0.1), (0.1, 0.2), (0.5, 0.6), (0.55, 0.65)])
    [(0.0, 0.3), (0.5, 0.65)]
    """
    out: list[list[float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1] + tol:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def hops_in(runs: list[tuple[float, float]], after: float, window_s: float, hop_s: float) -> tuple[int, int]:
    """The hops timed after ``after`` that unbroken ``runs`` of blocks allow at least (a window's worth from each
    run's start, then one every ``hop_s`` to its end; the pipeline's first comes a little after a window's worth),
    and the number of runs that end after ``after`` (a margin of one hop each for the tests).

    >>> hops_in([(0.0, 30.0), (40.0, 49.0), (50.0, 70.0)], 20.0, 10.0, 2.0)
    (10, 2)
    """
    due = [int((b - max(a + window_s, after)) // hop_s) for a, b in runs if b - window_s > a and b > after]
    return sum(max(0, d) for d in due), len(due)


def follow(pub: subprocess.Popen, poll: Callable[[], T] | None = None, timeout: float = 600.0) -> list[T]:
    """Wait for the load publisher ``pub`` (killed after ``timeout`` s, failing the test); what ``poll`` returned,
    asked twice a second meanwhile (none asked without it)."""
    seen: list[T] = []
    end = time.monotonic() + timeout
    while pub.poll() is None:
        if time.monotonic() > end:
            pub.kill()
            raise AssertionError(f"the load publisher ran beyond {timeout:.0f} s")
        time.sleep(0.5)
        if poll is not None:
            seen.append(poll())
    return seen


def load_publisher(endpoint: str, screens: int, seconds: float, speed: float) -> subprocess.Popen:
    """``monitor.apps.load_publisher``: ``screens`` JSON screens for ``seconds`` of data at ``speed``x real time
    into ``endpoint`` (its standard output, the blocks it sent, piped)."""
    return subprocess.Popen([sys.executable, "-m", "monitor.apps.load_publisher", endpoint, str(screens),
                             str(seconds), "json", str(speed)], stdout=subprocess.PIPE, text=True)


def overloading_screens(record_dir: Path, speed: float, overload: float = 3.0, least: int = 60) -> int:
    """How many load screens at ``speed``x real time (10 blocks/s each) offer ``overload`` times what an in-process
    daemon analyses on this machine now (at least ``least``): its capacity measured first, as the blocks per
    second it takes and analyses of a burst of 12,000 (60 screens, 20 s), shedding off. The machine's speed
    varied fivefold from day to day (2,000 to beyond 6,000 blocks/s), so a load fixed in blocks per second
    overloaded it twelvefold on one day and not at all on another."""
    with live_monitor(record_dir, shed=None) as (mon, _):
        pub = load_publisher(mon.endpoint, 60, 20.0, 10_000.0)
        assert wait_until(lambda: mon.counters.received > 0, 60)
        start, first = time.monotonic(), mon.counters.received
        assert pub.wait(60) == 0 and mon.wait_idle(60)
        capacity = (mon.counters.received - first) / (time.monotonic() - start)
    screens = max(least, round(overload * capacity / (10.0 * speed)))
    print(f"\ncapacity {capacity:.0f} blocks/s: {screens} screens at {speed:g}x offer {overload:g}x that")
    return screens


def wait_for_peer(session: zenoh.Session, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not list(session.info.peers_zid()):
        if time.monotonic() > end:
            raise TimeoutError("no Zenoh peer connected")
        time.sleep(0.05)


class Collector:
    """Subscribes to features and alerts of every screen and keeps them."""

    def __init__(self, session: zenoh.Session, prefix: str = "screens"):
        self.features: list[dict] = []
        self.alerts: list[dict] = []
        self._lock = threading.Lock()
        self._subs = [session.declare_subscriber(f"{prefix}/*/features", self._on_features),
                      session.declare_subscriber(f"{prefix}/*/alerts", self._on_alert)]

    def _on_features(self, s):
        with self._lock:
            self.features.append(json.loads(s.payload.to_bytes()))

    def _on_alert(self, s):
        with self._lock:
            self.alerts.append(json.loads(s.payload.to_bytes()))

    def wait(self, predicate, timeout: float = 60.0) -> bool:
        def holds():
            with self._lock:
                return predicate(self)

        return wait_until(holds, timeout)


@contextmanager
def daemon(record_dir, *extra: str, protocol: str = "tcp"):
    """``python -m monitor run`` as a subprocess listening on a free loopback port."""
    port = free_port()
    cmd = [sys.executable, "-m", "monitor", "run", "--listen", loopback(port, protocol), "--record-dir",
           str(record_dir), "--summary-every", "2", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: list[str] = []
    ready = threading.Event()

    def pump():
        for line in proc.stderr:
            lines.append(line)
            if "monitoring" in line:
                ready.set()

    threading.Thread(target=pump, daemon=True).start()
    try:
        if not ready.wait(30):
            raise RuntimeError("daemon did not start:\n" + "".join(lines))
        yield port, proc, lines
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()


@contextmanager
def live_monitor(record_dir, config=None, on_alert=None, sinks=(), **options):
    """An in-process :class:`Monitor` on a free loopback port, and a client session connected to it.

    Yields (monitor, client session); on exit the client closes, then the monitor stops.
    ``options``: further :class:`DaemonOptions` fields.
    """
    from monitor.live.daemon import DaemonOptions, Monitor
    from monitor.pipeline.config import MonitorConfig

    port = free_port()
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as session:
        opts = DaemonOptions(record_dir=record_dir, **options)
        mon = Monitor(session, config or MonitorConfig(), opts, on_alert=on_alert, sinks=sinks)
        mon.endpoint = loopback(port)  # where a test's own processes connect
        try:
            with client(port) as s:
                yield mon, s
        finally:
            mon.stop()


@contextmanager
def client(port: int):
    with zenoh.open(zenoh_config(connect=[loopback(port)])) as s:
        wait_for_peer(s)
        yield s
