"""``python -m monitor demo``: a simulated fleet streams to a live monitor over Zenoh on loopback.

Screen ``feeder-1`` runs healthy, then its spring group B weakens from 100 %
to 55 %; ``feeder-2`` stays healthy under a ±10 % varying load. Both stream at
``speed`` × real time from their own Zenoh session to the monitor's session (a
free port on 127.0.0.1, no router, no multicast). Alerts print as they happen;
the recording lands in ``demo-recordings/``; a per-screen summary ends it.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import zenoh

from .config import MonitorConfig
from .daemon import DaemonOptions, Monitor, format_alert
from .model import ScreenModel
from .publisher import stream
from .recording import RecordingReader
from .scenario import Scenario
from .transport import free_port, loopback, zenoh_config


def demo_fleet(duration_s: float, t0: float) -> list[Scenario]:
    onset = duration_s * 0.3
    return [
        Scenario(screen_id="feeder-1", duration_s=duration_s, fault_group="B", fault_health=0.55,
                 degrade=(onset, duration_s * 0.75), load_drift=0.05, seed=1, t0=t0),
        Scenario(screen_id="feeder-2", duration_s=duration_s, load_drift=0.1, seed=2, t0=t0),
    ]


def run(args) -> int:
    port = free_port()
    record_dir = Path(args.record_dir)
    model = ScreenModel()
    scenarios = demo_fleet(args.duration, round(time.time(), 3))
    print(f"demo: {len(scenarios)} simulated screens -> monitor over Zenoh on {loopback(port)}, "
          f"{args.duration:g} s of screen time at {args.speed:g}x ({args.duration / args.speed:.0f} s)")
    print("  feeder-1: healthy, then spring group B weakens to 55 % "
          f"(from {scenarios[0].degrade[0]:.0f} s to {scenarios[0].degrade[1]:.0f} s)")
    print("  feeder-2: healthy, material load varying +-10 %\n")
    t_start = scenarios[0].t0

    def show(a):
        print(f"  [{a.time - t_start:6.1f} s] {format_alert(a)}", flush=True)

    with zenoh.open(zenoh_config(listen=[loopback(port)])) as monitor_session, \
            zenoh.open(zenoh_config(connect=[loopback(port)])) as sensor_session:
        mon = Monitor(monitor_session, MonitorConfig(), DaemonOptions(record_dir=record_dir), on_alert=show)
        time.sleep(0.5)  # let the sensor session meet the monitor before the first block
        stop = threading.Event()
        try:
            sent = stream(sensor_session, model, scenarios, speed=args.speed, stop=stop)
        except KeyboardInterrupt:
            stop.set()
            sent = None
        mon.wait_idle()
        mon.stop()
    print("\nsummary (model-based estimate; the paper's Eq. 13 beside it):")
    for line in mon.summary_lines():
        print("  " + line)
    files = mon.recorder.files if mon.recorder else []
    recorded = sum(1 for f in files for m in RecordingReader(f) if m.topic.endswith("/centroid"))
    print(f"\n{sent if sent is not None else 'some'} blocks published, {recorded} recorded to "
          + ", ".join(str(f) for f in files))
    print(f"replay it: python -m replay {files[-1] if files else record_dir}")
    return 0
