"""``python -m monitor bench``: CPU cost figures (printed, never asserted).

- the simulator: CPU seconds per 60 s of one screen at 1 kHz;
- the daemon: CPU of a live monitor (Zenoh receive, validation, pipeline,
  publishing, MCAP recording) per screen streaming at 1 kHz, with the sensors in
  another process;
- replay: screen-seconds replayed per second, i.e. × real time per screen.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .model import ScreenModel
from .scenario import Scenario
from .simulator import simulate


def cpu(fn) -> float:
    """Process CPU seconds spent in ``fn()``."""
    t = time.process_time()
    fn()
    return time.process_time() - t


def bench_simulator(model: ScreenModel, seconds: float) -> list[tuple[str, float]]:
    cases = {
        "steady, noise": Scenario(duration_s=seconds),
        "step fault B:0.65": Scenario(duration_s=seconds, fault_group="B", fault_health=0.65, onset_s=seconds / 2),
        "degrading + load drift": Scenario(duration_s=seconds, fault_group="C", fault_health=0.3,
                                           degrade=(0, seconds), load_drift=0.1),
    }
    return [(name, cpu(lambda sc=sc: sum(1 for _ in simulate(model, sc)))) for name, sc in cases.items()]


def bench_daemon(screens: int, seconds: float) -> tuple[float, float, int]:
    """(monitor CPU s, screen-seconds processed, blocks) for ``screens`` sensors of ``seconds`` each."""
    import zenoh

    from .config import MonitorConfig
    from .daemon import DaemonOptions, Monitor
    from .transport import free_port, loopback, zenoh_config

    port = free_port()
    with tempfile.TemporaryDirectory() as tmp, zenoh.open(zenoh_config(listen=[loopback(port)])) as session:
        mon = Monitor(session, MonitorConfig(), DaemonOptions(record_dir=Path(tmp)))
        ids = [arg for i in range(screens) for arg in ("--screen", f"b{i}")]
        sensors = subprocess.Popen([sys.executable, "-m", "monitor", "simulate", *ids, "--duration", str(seconds),
                                    "--speed", "0", "--connect", loopback(port), "--t0", "1765000000"],
                                   stderr=subprocess.DEVNULL)
        t = time.process_time()
        sensors.wait()
        mon.wait_idle(120)
        used = time.process_time() - t
        blocks = mon.counters.accepted
        mon.stop()
    return used, blocks * 0.1, blocks


def bench_replay(paths: list[Path]) -> tuple[float, float, float]:
    """(wall s, CPU s, screen-seconds) to replay ``paths``."""
    from replay.replay import replay

    t, c = time.perf_counter(), time.process_time()
    result = replay(paths)
    wall, used = time.perf_counter() - t, time.process_time() - c
    data = sum(st.samples / st.fs for st in result.pipeline.screens.values())
    return wall, used, data


def run(args) -> int:
    model = ScreenModel()
    print(f"simulator: {args.seconds:g} s of one screen at 1 kHz (Newmark-beta, 4 substeps)")
    for name, s in bench_simulator(model, args.seconds):
        print(f"  {name:26} {s:6.3f} s CPU   ({args.seconds / s:6.0f}x real time)")
    used, data, blocks = bench_daemon(args.screens, args.seconds)
    print(f"\ndaemon: {args.screens} screens x {args.seconds:g} s at 1 kHz streamed over Zenoh ({blocks} blocks)")
    print(f"  {used:.2f} s CPU for {data:.0f} screen-seconds = {100 * used / data:.2f} % of a core per screen"
          f" (so one core carries about {data / used:.0f} screens)")
    recordings = sorted(Path(args.recordings).glob("*.mcap"))
    if recordings:
        wall, used, data = bench_replay(recordings)
        print(f"\nreplay: {len(recordings)} recordings in {args.recordings}, {data:.0f} screen-seconds")
        print(f"  {wall:.2f} s wall, {used:.2f} s CPU = {data / wall:.0f}x real time per screen")
    return 0
