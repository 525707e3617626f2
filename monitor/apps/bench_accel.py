"""``monitor bench``'s accelerometer figure: what a screen on accelerometers costs beside one on centroid signals.

The same simulated screens (one with a B fault) as CentroidBlocks, and as the AccelBlocks of four
corner sensors and of six (the corners and two mid-side), calibrated (±0.3 %), are each fed block by
block to a fresh pipeline, as the daemon feeds it: on AccelBlocks that is the fusion and the sensor
check, then the same analysis; the four corners once more with ``[sensors] sensitivity_tolerance = 0``
(without the tolerance check's misfit per block and the fits with a covariance, one screen at a time).
CPU of the pipeline only (the blocks are simulated beforehand), the feeds taken in turn, best of
``repeats`` each (the first run pays for the caches); the ratios are to the centroid feed of the same
run, and the default's to the run with 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from ..physics.accelerometers import Layout, SensorSpec, default_layout
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate_fleet
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..records import Block

__all__ = ["AccelReport", "bench_accel", "format_accel_bench", "six_sensors"]


@dataclass
class AccelReport:
    screens: int
    seconds: float
    cpu: dict[int, float]  # sensors (0: CentroidBlocks) -> pipeline CPU s for all the screens
    untold_cpu: float | None = None  # the four corners with [sensors] sensitivity_tolerance = 0


def six_sensors(sensitivity_error: float = 0.003) -> Layout:
    """The four corners and two sensors mid-side, at (0, 0.2, ±1.5) m."""
    corners = default_layout(sensitivity_error=sensitivity_error)
    mid = (SensorSpec("mid-left", (0.0, 0.2, 1.5)), SensorSpec("mid-right", (0.0, 0.2, -1.5)))
    return replace(corners, sensors=corners.sensors + mid)


def _pipeline_cpu(blocks: list[Block], cfg: MonitorConfig | None = None) -> float:
    p = Pipeline(cfg or MonitorConfig())
    t = time.process_time()
    for b in blocks:
        p.update(b)
    return time.process_time() - t


def bench_accel(model: ScreenModel, screens: int = 4, seconds: float = 30.0, repeats: int = 2) -> AccelReport:
    """Simulate ``screens`` × ``seconds`` on each feed and time the pipeline on them."""
    base = [Scenario(screen_id=f"a{i:02d}", duration_s=seconds, seed=i, fault_group="B" if i == 0 else None,
                     fault_health=0.6 if i == 0 else 1.0, onset_s=seconds / 2) for i in range(screens)]
    feeds = {0: list(simulate_fleet(model, base))}
    for layout in (default_layout(sensitivity_error=0.003), six_sensors()):
        feeds[len(layout.sensors)] = list(simulate_fleet(model, [replace(sc, accel=layout) for sc in base]))
    best, untold = {k: float("inf") for k in feeds}, float("inf")
    off = MonitorConfig.from_toml("[sensors]\nsensitivity_tolerance = 0\n")
    for _ in range(repeats):
        for k, blocks in feeds.items():
            best[k] = min(best[k], _pipeline_cpu(blocks))
        untold = min(untold, _pipeline_cpu(feeds[4], off))
    return AccelReport(screens, seconds, best, untold)


def format_accel_bench(r: AccelReport) -> list[str]:
    """The report's lines.

    >>> for line in format_accel_bench(AccelReport(2, 10.0, {0: 0.02, 4: 0.25}, 0.2))[1:]:
    ...     print(line)
      centroid blocks (6 channels)       0.02 s CPU = 0.10 % of a core per screen
      4 accelerometers (12 channels)     0.25 s CPU = 1.25 % of a core per screen, 12.5x the centroid blocks'
      4, sensitivity_tolerance = 0       0.20 s CPU = 1.00 % of a core per screen: the default costs 1.25x that
    """
    data = r.screens * r.seconds
    lines = [f"\naccelerometers: {r.screens} screens x {r.seconds:g} s at 1 kHz, pipeline only, block by block "
             "(as the daemon runs it); sensors calibrated to 0.3 %"]
    for k, used in r.cpu.items():
        what = "centroid blocks (6 channels)" if k == 0 else f"{k} accelerometers ({3 * k} channels)"
        line = f"  {what:32} {used:6.2f} s CPU = {100 * used / data:.2f} % of a core per screen"
        lines.append(line if k == 0 else f"{line}, {used / r.cpu[0]:.1f}x the centroid blocks'")
    if r.untold_cpu is not None and 4 in r.cpu:
        lines.append(f"  {'4, sensitivity_tolerance = 0':32} {r.untold_cpu:6.2f} s CPU = {100 * r.untold_cpu / data:.2f} "
                     f"% of a core per screen: the default costs {r.cpu[4] / r.untold_cpu:.2f}x that")
    return lines
