"""``monitor bench --live N``: the daemon's live capacity, N screens streamed in real time.

A ``monitor run`` subprocess (recording with its defaults) takes N screens at
1 kHz in 100-sample JSON blocks from a cheap publisher process
(:mod:`monitor.apps.load_publisher`: pre-encoded payloads, one faulty screen).
Measured in the same run: the daemon's cores (its CPU time ÷ wall time, from
/proc), its peak memory, blocks dropped (its own counters), the screens it sheds
at the end (overload), the screens that got features at all (``seen``: the shed ones take turns), the
features of each screen never shed in the run against the hops due, the latency from a window's last sample to its
features arriving at a subscriber, and the alerts. ``views``: the same with the
dashboard (a fleet page open), the Foxglove server and the OPC UA server on.
"""

from __future__ import annotations

import http.client
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..live.transport import free_port, loopback, open_session, zenoh_config

__all__ = ["LiveRun", "bench_live", "format_live"]


@dataclass
class LiveRun:
    screens: int
    views: bool
    workers: int
    seconds: float
    published: int
    dropped: int
    cores: float
    rss_mb: float
    hops_min: int  # features of the screen never shed in the run that got fewest (0: every screen was)
    hops_due: int
    p50_s: float
    p99_s: float
    alerts: list[tuple[str, str | None]]  # (screen, location) of the spring_fault raises
    restarts: int = 0  # worker processes that died and were started again during the run
    encoding: str = "json"  # the blocks' (json or protobuf)
    shed: int = 0  # screens the daemon sheds at the end (overload: their blocks turned away, not analysed)
    shedding: bool = True  # the daemon may shed (False: run with --no-shed)
    analysed: int = 0  # screens with features (shed ones take turns: README, Overload)


def _tree(pid: int) -> list[int]:
    """``pid`` and its child processes (a daemon's ``--workers``)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
    return [pid, *kids]


def _cpu_s(pids: list[int]) -> float:
    """CPU seconds of a process tree: the first pid's own and its reaped children's (a worker that died
    and was started again), and the others' own (those gone meanwhile are skipped: their parent has them)."""
    total = 0
    for i, pid in enumerate(pids):
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += sum(int(f) for f in fields[11:15 if i == 0 else 13])
    return total / os.sysconf("SC_CLK_TCK")


def _rss_mb(pids: list[int]) -> float:
    """Peak resident memory, summed over the processes, MB."""
    total = 0
    for pid in pids:
        try:
            lines = Path(f"/proc/{pid}/status").read_text().splitlines()
        except OSError:
            continue  # gone meanwhile
        total += sum(int(line.split()[1]) for line in lines if line.startswith("VmHWM:"))
    return total / 1024


def _start_daemon(port: int, record: str, views: bool, workers: int, shed: bool) -> tuple[subprocess.Popen[str], int | None]:
    http = free_port() if views else None
    extra = ["--http", f"127.0.0.1:{http}", "--foxglove", f"127.0.0.1:{free_port()}",
             "--opcua", f"opc.tcp://127.0.0.1:{free_port()}"] if views else []
    extra += [] if shed else ["--no-shed"]
    proc = subprocess.Popen([sys.executable, "-m", "monitor", "run", "--listen", loopback(port), "--record-dir",
                             record, "--summary-every", "3600", "--workers", str(workers), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    ready = "workers monitoring" if workers > 1 else "monitoring"
    for line in proc.stderr:  # up once it says it is monitoring (after its views started; every worker)
        if ready in line:
            break
    threading.Thread(target=proc.stderr.read, daemon=True).start()
    return proc, http


def _watch_fleet_page(port: int, stop: threading.Event) -> None:
    """An open fleet page: read its event stream until told to stop (or the daemon goes)."""
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/events/fleet", timeout=30) as r:
            while not stop.is_set() and r.read(4096):
                pass
    except (OSError, http.client.HTTPException):
        pass


def bench_live(screens: int, seconds: float = 40.0, views: bool = False, workers: int = 1,
               encoding: str = "json", shed: bool = True) -> LiveRun:
    port = free_port()
    got: list[tuple[str, float, float]] = []  # (screen, feature time, arrival)
    alerts: list[tuple[str, str | None] | None] = []
    turned_away: set[str] = set()  # screens whose not_monitored was raised
    with tempfile.TemporaryDirectory() as tmp:
        proc, http = _start_daemon(port, tmp, views, workers, shed)
        pids = _tree(proc.pid)
        stop = threading.Event()
        try:
            with open_session(zenoh_config(connect=[loopback(port)])) as s:
                time.sleep(1.0)
                s.declare_subscriber("screens/*/features", lambda m: got.append(
                    (str(m.key_expr), json.loads(m.payload.to_bytes())["time"], time.time())))
                s.declare_subscriber("screens/*/alerts", lambda m: _alert(json.loads(m.payload.to_bytes()), alerts,
                                                                           turned_away))
                if http:
                    threading.Thread(target=_watch_fleet_page, args=(http, stop), daemon=True).start()
                cpu0, t0 = _cpu_s(pids), time.monotonic()
                pub = subprocess.run([sys.executable, "-m", "monitor.apps.load_publisher", loopback(port),
                                      str(screens), str(seconds), encoding], capture_output=True, text=True,
                                     check=True)
                time.sleep(2.0)  # the last hops
                end = _tree(proc.pid)
                cores = (_cpu_s(end) - cpu0) / (time.monotonic() - t0)
                _settle(got)  # a backlog's features still coming count (late: the latency says so)
                status = [json.loads(r.ok.payload.to_bytes()) for r in s.get("screens/*/status", timeout=10)
                          if r.ok is not None]
            rss = _rss_mb(end)
        finally:
            stop.set()
            proc.terminate()
            proc.wait(60)
    counts: dict[str, int] = {}
    for k, _, _ in got:
        counts[k] = counts.get(k, 0) + 1
    lat = np.array([arr - t for _, t, arr in got]) if got else np.array([np.nan])
    daemons: dict[Any, dict[str, Any]] = {m.get("worker"): m for st in status if (m := st.get("monitor"))}
    dropped = sum(int(m.get("dropped_queue_full", 0)) for m in daemons.values()) if len(daemons) == workers else -1
    shed_ids = {st["screen_id"] for st in status if st.get("shed")}
    ids = [f"load{i:05d}" for i in range(screens)]
    kept = [counts.get(f"screens/{sid}/features", 0) for sid in ids if sid not in shed_ids | turned_away]
    return LiveRun(screens, views, workers, seconds, int(pub.stdout.strip() or 0), dropped, cores, rss,
                   min(kept, default=0),
                   int((seconds - 10.3) // 2) + 1, float(np.percentile(lat, 50)), float(np.percentile(lat, 99)),
                   sorted(a for a in alerts if a is not None), len(set(end) - set(pids)), encoding, len(shed_ids), shed,
                   sum(counts.get(f"screens/{sid}/features", 0) > 0 for sid in ids))


def _alert(a: dict[str, Any], spring: list[tuple[str, str | None] | None], turned_away: set[str]) -> None:
    """Note a spring_fault raised (screen, group) and a screen turned away (not_monitored raised)."""
    if a.get("active") and a.get("kind") == "spring_fault":
        spring.append((a["screen_id"], a["location"]))
    elif a.get("active") and a.get("kind") == "not_monitored":
        turned_away.add(a["screen_id"])


def _settle(got: list[Any], quiet_s: float = 3.0, limit_s: float = 120.0) -> None:
    """Wait until ``got`` has not grown for ``quiet_s`` (at most ``limit_s``)."""
    end, n = time.monotonic() + limit_s, -1
    while len(got) != n and time.monotonic() < end:
        n = len(got)
        time.sleep(quiet_s)


def format_live(runs: list[LiveRun]) -> list[str]:
    """The table: one line per run; ``shed`` is ``off`` for a daemon run with ``--no-shed``.

    >>> from dataclasses import replace
    >>> r = LiveRun(1000, False, 2, 120.0, 1200000, 30619, 1.79, 1044.0, 42, 55, 30.98, 58.68,
    ...             [("load00000", "B")], shed=592, analysed=1000)
    >>> print("\\n".join(format_live([r, replace(r, shedding=False, shed=0, dropped=204146, hops_min=5)])[2:]))
         1000      json       2   off 1200000   30619   592  1000  1.79   1044    42/55      30.98/ 58.68 s  load00000 B
         1000      json       2   off 1200000  204146   off  1000  1.79   1044     5/55      30.98/ 58.68 s  load00000 B
    """
    lines = ["\nlive: N screens at 1 kHz in real time (100-sample blocks) into a recording daemon"]
    lines.append(f"  {'screens':>7} {'blocks in':>9} {'workers':>7} {'views':>5} {'blocks':>7} {'dropped':>7} {'shed':>5} "
                 f"{'seen':>5} {'cores':>5} {'RSS MB':>6} {'hops min/due':>12} {'latency p50/p99':>16}  spring alerts")
    for r in runs:
        alerts = ", ".join(f"{sid} {loc}" for sid, loc in r.alerts) or "none"
        lines.append(f"  {r.screens:7d} {r.encoding:>9} {r.workers:7d} {'on' if r.views else 'off':>5} {r.published:7d} {r.dropped:7d} "
                     f"{r.shed if r.shedding else 'off':>5} {r.analysed:5d} {r.cores:5.2f} {r.rss_mb:6.0f} {r.hops_min:5d}/{r.hops_due:<6d} "
                     f"{r.p50_s:6.2f}/{r.p99_s:6.2f} s  {alerts}"
                     + (f"  ({r.restarts} worker restarts)" if r.restarts else ""))
    pairs = [(a, b) for a in runs for b in runs if a.screens == b.screens and a.workers == b.workers
             and a.encoding == b.encoding and not a.views and b.views]
    for off, on in pairs:
        lines.append(f"  {off.screens} screens: the views cost {on.cores / off.cores:.2f}x the cores "
                     f"(p99 latency {off.p99_s:.2f} -> {on.p99_s:.2f} s)")
    return lines
