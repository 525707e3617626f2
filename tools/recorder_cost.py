"""The recorder's share of the daemon's per-block cost, with and without raw blocks recorded.

    PYTHONPATH=. python tools/recorder_cost.py [SCREENS] [SECONDS]     # default 10 screens, 20 s

A development measurement behind the README's figure (section "The monitor daemon"): pre-encoded JSON
CentroidBlocks (simulated, one screen faulty) go through ``Monitor._handle`` of a real daemon (a Zenoh
session on loopback, no peer), each configuration with a fresh pipeline; the cost is the process's CPU
time (all threads: the recorder's 1 s flushes run on the worker) per block, best of three rounds.
"""

from __future__ import annotations

import logging
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import zenoh

from monitor.io.codec import encode
from monitor.live.daemon import DaemonOptions, Monitor
from monitor.live.transport import free_port, loopback, open_session, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate_fleet

T0 = 1765000000.0
CONFIGS: dict[str, dict[str, Any]] = {"no recording": {"record_dir": None}, "recording everything (default)": {},
           "--record-raw none (ring only)": {"record_raw": "none"}}


def payloads(screens: int, seconds: float) -> list[tuple[str, bytes]]:
    scs = [Scenario(screen_id=f"s{i:03d}", duration_s=seconds, fault_group="B" if i == 0 else None,
                    fault_health=0.6 if i == 0 else 1.0, seed=i, t0=T0) for i in range(screens)]
    return [(f"screens/{b.screen_id}/centroid", encode(b)) for b in simulate_fleet(ScreenModel(), scs)]


def cost(session: zenoh.Session, blocks: list[tuple[str, bytes]], folder: Path, options: dict[str, Any]) -> float:
    """CPU seconds per block through a fresh monitor's ``_handle`` (recording into ``folder``)."""
    mon = Monitor(session, options=DaemonOptions(**{"record_dir": folder, **options}))
    try:
        cpu = time.process_time()
        for k, payload in blocks:
            mon._handle(k, payload, time.monotonic(), "json")
        return (time.process_time() - cpu) / len(blocks)
    finally:
        mon.stop()


def main(screens: int = 10, seconds: float = 20.0) -> None:
    logging.getLogger("monitor").setLevel(logging.ERROR)  # the faulty screen's alert lines
    blocks = payloads(screens, seconds)
    best = dict.fromkeys(CONFIGS, float("inf"))
    with open_session(zenoh_config(listen=[loopback(free_port())])) as session, tempfile.TemporaryDirectory() as tmp:
        for r in range(3):
            for i, (name, options) in enumerate(CONFIGS.items()):
                best[name] = min(best[name], cost(session, blocks, Path(tmp) / f"{r}-{i}", options))
    base = best["no recording"]
    size = sum(len(p) for _, p in blocks) / len(blocks)
    print(f"{len(blocks)} JSON blocks ({screens} screens x {seconds:g} s, {size / 1e3:.1f} kB each)")
    for name, c in best.items():
        share = "" if name == "no recording" else f", recorder {100 * (c - base) / c:.0f} % of it"
        print(f"  {name:32} {1e6 * c:6.0f} us CPU per block{share}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 10, float(args[1]) if len(args) > 1 else 20.0)
