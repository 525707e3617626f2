"""``python -m monitor demo``: a simulated fleet streams to a live monitor over Zenoh on loopback.

Screen ``feeder-1`` runs healthy, then its spring group B weakens from 100 %
to 55 %; ``feeder-2`` stays healthy under a ±10 % varying load. Both stream at
``speed`` × real time from their own Zenoh session to the monitor's session (a
free port on 127.0.0.1, no router, no multicast). Alerts are told as they happen;
the recording lands in ``demo-recordings/``; a per-screen summary ends it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from ..io.reader import RecordingReader
from ..live.daemon import DaemonOptions, Monitor
from ..live.publisher import stream
from ..live.transport import free_port, loopback, zenoh_config
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..pipeline.config import MonitorConfig
from ..pipeline.text import format_alert
from ..records import Alert

__all__ = ["run_demo", "demo_fleet", "format_ending", "DemoResult"]


@dataclass
class DemoResult:
    sent: int | None  # blocks published (None: interrupted)
    recorded: int  # blocks in the recording
    files: list[Path] = field(default_factory=list)
    summary_lines: list[str] = field(default_factory=list)


def demo_fleet(duration_s: float, t0: float) -> list[Scenario]:
    onset = duration_s * 0.3
    return [
        Scenario(screen_id="feeder-1", duration_s=duration_s, fault_group="B", fault_health=0.55,
                 degrade=(onset, duration_s * 0.75), load_drift=0.05, seed=1, t0=t0),
        Scenario(screen_id="feeder-2", duration_s=duration_s, load_drift=0.1, seed=2, t0=t0),
    ]


def run_demo(duration_s: float, speed: float, record_dir: Path, say: Callable[[str], None]) -> DemoResult:
    """Run the demo; ``say`` gets each line to show (the header, then the alerts as they happen)."""
    port = free_port()
    scenarios = demo_fleet(duration_s, round(time.time(), 3))
    degrade = scenarios[0].degrade or (0.0, 0.0)
    say(f"demo: {len(scenarios)} simulated screens -> monitor over Zenoh on {loopback(port)}, "
        f"{duration_s:g} s of screen time at {speed:g}x ({duration_s / speed:.0f} s)")
    say(f"  feeder-1: healthy, then spring group B weakens to 55 % (from {degrade[0]:.0f} s to {degrade[1]:.0f} s)")
    say("  feeder-2: healthy, material load varying +-10 %\n")
    t_start = scenarios[0].t0

    def show(a: Alert) -> None:
        say(f"  [{a.time - t_start:6.1f} s] {format_alert(a)}")

    with zenoh.open(zenoh_config(listen=[loopback(port)])) as monitor_session, \
            zenoh.open(zenoh_config(connect=[loopback(port)])) as sensor_session:
        mon = Monitor(monitor_session, MonitorConfig(), DaemonOptions(record_dir=record_dir), on_alert=show)
        time.sleep(0.5)  # let the sensor session meet the monitor before the first block
        stop = threading.Event()
        sent: int | None
        try:
            sent = stream(sensor_session, ScreenModel(), scenarios, speed=speed, stop=stop)
        except KeyboardInterrupt:
            stop.set()
            sent = None
        mon.wait_idle()
        mon.stop()
    files = mon.recorder.files if mon.recorder else []
    recorded = sum(1 for f in files for m in RecordingReader(f) if m.topic.endswith("/centroid"))
    return DemoResult(sent, recorded, list(files), mon.summary_lines())


def format_ending(r: DemoResult, record_dir: Path) -> str:
    """The summary that ends the demo."""
    lines = ["\nsummary (model-based estimate; the paper's Eq. 13 beside it):"]
    lines += ["  " + line for line in r.summary_lines]
    lines.append(f"\n{r.sent if r.sent is not None else 'some'} blocks published, {r.recorded} recorded to "
                 + ", ".join(str(f) for f in r.files))
    lines.append(f"replay it: python -m replay {r.files[-1] if r.files else record_dir}")
    return "\n".join(lines)
