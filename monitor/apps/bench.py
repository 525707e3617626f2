"""``python -m monitor bench``: CPU cost figures (printed, never asserted).

- the simulator: CPU seconds per 60 s of one screen at 1 kHz;
- the daemon: CPU of a live monitor (Zenoh receive, validation, pipeline,
  publishing, MCAP recording) per screen streaming at 1 kHz, with the sensors in
  another process; on centroid blocks, and on four corner accelerometers' blocks;
- replay: screen-seconds replayed per second, i.e. × real time per screen;
- the encodings: decoding a block, and replay as a whole process, JSON beside protobuf
  (:mod:`monitor.apps.bench_encoding`);
- batching: the pipeline batched against one block at a time, and the Kalman smoothing against a
  per-sample filterpy loop (:mod:`monitor.apps.bench_batch`);
- accelerometers: the pipeline on four and six sensors' AccelBlocks against the same screens'
  CentroidBlocks (:mod:`monitor.apps.bench_accel`).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..io.replay import replay
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate
from .bench_accel import AccelReport, bench_accel, format_accel_bench
from .bench_batch import BatchReport, bench_batching, format_batching
from .bench_encoding import EncodingReport, bench_encodings, format_encodings

__all__ = ["bench", "format_bench", "BenchReport", "bench_simulator", "bench_daemon", "bench_replay", "cpu"]


def cpu(fn: Callable[[], object]) -> float:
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
    def run(sc: Scenario) -> Callable[[], int]:
        return lambda: sum(1 for _ in simulate(model, sc))

    return [(name, cpu(run(sc))) for name, sc in cases.items()]


ACCEL_SPEED = 20.0  # x real time the accelerometer screens stream at (unpaced, they would overflow the queue)


def bench_daemon(screens: int, seconds: float, accel: bool = False) -> tuple[float, float, int, int]:
    """(monitor CPU s, screen-seconds processed, blocks taken, blocks dropped on a full queue) for ``screens``
    sensors of ``seconds`` each: centroid blocks as fast as they come, or with ``accel`` four corner
    accelerometers' blocks at ``ACCEL_SPEED`` × real time."""
    import zenoh

    from ..live.daemon import DaemonOptions, Monitor
    from ..live.transport import free_port, loopback, zenoh_config
    from ..pipeline.config import MonitorConfig

    port = free_port()
    with tempfile.TemporaryDirectory() as tmp, zenoh.open(zenoh_config(listen=[loopback(port)])) as session:
        mon = Monitor(session, MonitorConfig(), DaemonOptions(record_dir=Path(tmp)))
        ids = [arg for i in range(screens) for arg in ("--screen", f"b{i}")]
        feed = ["--accel", "corners", "--speed", str(ACCEL_SPEED)] if accel else ["--speed", "0"]
        sensors = subprocess.Popen([sys.executable, "-m", "monitor", "simulate", *ids, "--duration", str(seconds),
                                    *feed, "--connect", loopback(port), "--t0", "1765000000"],
                                   stderr=subprocess.DEVNULL)
        t = time.process_time()
        sensors.wait()
        mon.wait_idle(120)
        used = time.process_time() - t
        blocks, dropped = mon.counters.accepted, mon.counters.dropped_queue_full
        mon.stop()
    return used, blocks * 0.1, blocks, dropped


def bench_replay(paths: Sequence[Path]) -> tuple[float, float, float]:
    """(wall s, CPU s, screen-seconds) to replay ``paths``."""
    t, c = time.perf_counter(), time.process_time()
    result = replay(paths)
    wall, used = time.perf_counter() - t, time.process_time() - c
    data = sum(s.samples / s.fs for s in map(result.snapshot, result.screen_ids))
    return wall, used, data


@dataclass
class BenchReport:
    seconds: float  # simulated per case
    screens: int  # for the daemon figure
    simulator: list[tuple[str, float]]  # (case, CPU s)
    daemon: tuple[float, float, int, int]  # (CPU s, screen-seconds, blocks, dropped)
    recordings: str  # the folder replayed
    replay: tuple[float, float, float] | None  # (wall s, CPU s, screen-seconds); None: no recordings
    replayed: list[Path] = field(default_factory=list)
    encodings: EncodingReport | None = None
    batching: BatchReport | None = None
    accel: AccelReport | None = None
    accel_daemon: tuple[float, float, int, int] | None = None  # the same as daemon, on accelerometers
    accel_seconds: float = 0.0


def bench(seconds: float = 60.0, screens: int = 10, recordings: str | Path = "recordings") -> BenchReport:
    """Measure the figures (the daemon's with ``screens`` sensors in another process; batching on at
    most 8 screens × 15..30 s: :func:`~monitor.apps.bench_batch.bench_batching`; accelerometers on at most
    4: :func:`~monitor.apps.bench_accel.bench_accel`)."""
    sim = bench_simulator(ScreenModel(), seconds)
    daemon = bench_daemon(screens, seconds)
    paths = sorted(Path(recordings).glob("*.mcap"))
    replayed = bench_replay(paths) if paths else None
    encodings = bench_encodings(ScreenModel(), screens, seconds)
    short = min(max(seconds, 15.0), 30.0)  # a few s each
    batching = bench_batching(ScreenModel(), min(screens, 8), short)
    accel = bench_accel(ScreenModel(), min(screens, 4), short)
    accel_s = min(seconds, 120.0)
    accel_daemon = bench_daemon(screens, accel_s, accel=True)
    return BenchReport(seconds, screens, sim, daemon, str(recordings), replayed, paths, encodings, batching, accel,
                       accel_daemon, accel_s)


def format_bench(r: BenchReport) -> str:
    lines = [f"simulator: {r.seconds:g} s of one screen at 1 kHz (Newmark-beta, 4 substeps)"]
    lines += [f"  {name:26} {s:6.3f} s CPU   ({r.seconds / s:6.0f}x real time)" for name, s in r.simulator]
    lines += _daemon_lines(f"daemon: {r.screens} screens x {r.seconds:g} s at 1 kHz streamed over Zenoh", r.daemon)
    if r.replay is not None:
        wall, used, data = r.replay
        lines.append(f"\nreplay: {len(r.replayed)} recordings in {r.recordings}, {data:.0f} screen-seconds")
        lines.append(f"  {wall:.2f} s wall, {used:.2f} s CPU = {data / wall:.0f}x real time per screen")
    if r.encodings is not None:
        lines += format_encodings(r.encodings)
    if r.batching is not None:
        lines += format_batching(r.batching)
    if r.accel is not None:
        lines += format_accel_bench(r.accel)
    if r.accel_daemon is not None:
        lines += _daemon_lines(f"daemon on accelerometers: {r.screens} screens x {r.accel_seconds:g} s of four corner "
                               f"sensors at 1 kHz streamed over Zenoh at {ACCEL_SPEED:g}x real time", r.accel_daemon)
    return "\n".join(lines)


def _daemon_lines(head: str, daemon: tuple[float, float, int, int]) -> list[str]:
    """The daemon figure's lines.

    >>> print("\\n".join(_daemon_lines("daemon: 2 screens", (2.0, 100.0, 1000, 0))))
    <BLANKLINE>
    daemon: 2 screens (1000 blocks, 0 dropped)
      2.00 s CPU for 100 screen-seconds = 2.00 % of a core per screen (so one core carries about 50 screens)
    """
    used, data, blocks, dropped = daemon
    return [f"\n{head} ({blocks} blocks, {dropped} dropped)",
            f"  {used:.2f} s CPU for {data:.0f} screen-seconds = {100 * used / max(data, 1e-9):.2f} % of a core per "
            f"screen (so one core carries about {data / max(used, 1e-9):.0f} screens)"]
