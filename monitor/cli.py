"""``python -m monitor``: paper | simulate | run | demo | evaluate | bench."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from .cli_common import add_zenoh_options, session_from_args, setup_logging
from .config import ConfigError
from .contract import DEFAULT_PREFIX, encode_block, key
from .fleet import parse_fleet, scenario_from
from .model import ScreenModel
from .params import ParamsError, load_params
from .recorder import Recorder
from .scenario import DEFAULT_NOISE_UM, Scenario, ScenarioError
from .simulator import simulate_fleet


def _model(args) -> ScreenModel:
    return ScreenModel(load_params(args.screen_params)) if getattr(args, "screen_params", None) else ScreenModel()


def cmd_paper(args) -> int:
    from .paper import format_report, reproduce

    r = reproduce(_model(args))
    print(json.dumps(r, indent=2) if args.json else format_report(r))
    return 0


def scenarios_from_args(args) -> list:
    """The simulated screens: a fleet file, or one scenario per ``--screen``."""
    if args.fleet:
        return parse_fleet(Path(args.fleet).read_text())
    base = {"duration_s": args.duration, "fs": args.fs, "block": args.block, "mass": args.mass,
            "load_drift": args.load_drift, "force": args.force, "ramp_s": args.ramp,
            "noise_um": args.noise, "onset_s": args.onset, "drive_hz": args.drive_hz}
    if args.fault:
        base["fault"] = args.fault
    if args.degrade:
        base["degrade"] = args.degrade
    if args.clear is not None:
        base["clear_s"] = args.clear
    if args.t0 is not None:
        base["t0"] = args.t0
    ids = args.screen or ["s1"]
    return [scenario_from({**base, "screen_id": sid, "seed": args.seed + i}) for i, sid in enumerate(ids)]


def write_simulation(model: ScreenModel, scenarios: list, out: Path, prefix: str = DEFAULT_PREFIX) -> int:
    """Simulate as fast as possible into one MCAP file; returns the number of blocks."""
    n = 0
    with Recorder(out) as rec:
        for sc in scenarios:
            rec.metadata("scenario", sc.metadata())
        for b in simulate_fleet(model, scenarios):
            rec.write(key(prefix, b.screen_id, "centroid"), b.t0, encode_block(b), sequence=b.seq)
            n += 1
    return n


def cmd_simulate(args) -> int:
    scenarios = scenarios_from_args(args)
    model = _model(args)
    if args.t0 is None:  # screens that do not set their own t0 start now
        now = round(time.time(), 3)
        scenarios = [replace(s, t0=now) if s.t0 == Scenario.t0 else s for s in scenarios]
    if args.out:
        n = write_simulation(model, scenarios, Path(args.out), args.prefix)
        print(f"wrote {n} blocks of {len(scenarios)} screen(s) to {args.out}", file=sys.stderr)
        return 0
    from .publisher import publish

    return publish(model, scenarios, args)


def cmd_run(args) -> int:
    import signal
    import threading

    import zenoh

    from .config import MonitorConfig
    from .daemon import DaemonOptions, Monitor

    setup_logging(args.log_level)
    cfg = MonitorConfig.load(args.config)
    opts = DaemonOptions(prefix=args.prefix, record_dir=None if args.no_record else Path(args.record_dir),
                         rotate_bytes=int(args.rotate_mb * (1 << 20)), rotate_s=args.rotate_min * 60,
                         state_dir=Path(args.state_dir) if args.state_dir else None,
                         summary_every_s=args.summary_every)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(session_from_args(args, serve=True)) as session:
        mon = Monitor(session, cfg, opts)
        deadline = time.monotonic() + args.duration if args.duration else None
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            stop.wait(0.2)
        mon.stop()
    for line in mon.summary_lines():
        print(line)
    return 0


def cmd_demo(args) -> int:
    from .demo import run

    setup_logging("ERROR")  # the demo prints alerts itself
    return run(args)


def cmd_evaluate(args) -> int:
    from .evaluate import run

    return run(args)


def cmd_bench(args) -> int:
    from .bench import run

    return run(args)


def _add_sim_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--screen", action="append", help="screen id (repeatable); default s1")
    p.add_argument("--fleet", help="TOML fleet file: one scenario per screen (overrides the options below)")
    p.add_argument("--fault", help="GROUP:HEALTH, e.g. B:0.65")
    p.add_argument("--onset", type=float, default=0.0, help="s: the step fault appears here (default 0)")
    p.add_argument("--degrade", help="START:END s: health falls linearly from 1 to the fault's value")
    p.add_argument("--clear", type=float, help="s: the fault is repaired here")
    p.add_argument("--mass", type=float, default=1.0, help="material-mass factor (x m2, default 1)")
    p.add_argument("--load-drift", type=float, nargs="?", const=0.1, default=0.0,
                   help="slow random load variation, fraction of m2 (default off; bare flag: 0.1)")
    p.add_argument("--force", type=float, default=1.0, help="exciting-force factor (default 1)")
    p.add_argument("--drive-hz", type=float, help="exciter frequency, Hz (default: the screen's 16.167)")
    p.add_argument("--ramp", type=float, default=0.0, help="start-up ramp duration, s (default 0: running)")
    p.add_argument("--noise", type=float, default=DEFAULT_NOISE_UM,
                   help=f"white noise, um RMS on x,y,z and urad RMS on angles (default {DEFAULT_NOISE_UM:g})")
    p.add_argument("--duration", type=float, default=60.0, help="s (default 60)")
    p.add_argument("--fs", type=float, default=1000.0, help="sampling rate, Hz (default 1000)")
    p.add_argument("--block", type=int, default=100, help="samples per block (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--t0", type=float, help="UNIX time of the first sample (default: now)")
    p.add_argument("--screen-params", help="TOML file describing another screen (default: Table 1)")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m monitor", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("paper", help="the model beside the paper's tables")
    p.add_argument("--json", action="store_true", help="one JSON object instead of tables")
    p.add_argument("--screen-params", help="TOML file describing another screen")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("simulate", help="simulated sensor: to an MCAP file (--out) or over Zenoh")
    _add_sim_options(p)
    p.add_argument("--out", help="write an MCAP recording as fast as possible, no network")
    p.add_argument("--prefix", default=DEFAULT_PREFIX, help="key prefix (default screens)")
    p.add_argument("--speed", type=float, default=1.0, help="live: x real time (default 1; 0: no pacing)")
    add_zenoh_options(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("run", help="the monitor daemon: subscribe, analyse, alert, publish, record")
    add_zenoh_options(p)
    p.add_argument("--prefix", default=DEFAULT_PREFIX, help="key prefix (default screens)")
    p.add_argument("--config", help="monitor settings TOML (see README); default: built-in")
    p.add_argument("--record-dir", default="monitor-recordings", help="MCAP folder (default monitor-recordings)")
    p.add_argument("--no-record", action="store_true", help="do not record")
    p.add_argument("--rotate-mb", type=float, default=256.0, help="start a new file past this size (default 256)")
    p.add_argument("--rotate-min", type=float, default=60.0, help="start a new file after this long (default 60)")
    p.add_argument("--state-dir", help="folder for learned baselines (with baseline = \"learn\")")
    p.add_argument("--summary-every", type=float, default=30.0, help="s between health summary lines")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: run until signalled)")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("demo", help="simulated screens -> live monitor over Zenoh, alerts, recording")
    p.add_argument("--duration", type=float, default=150.0, help="s of screen time (default 150)")
    p.add_argument("--speed", type=float, default=4.0, help="x real time (default 4: under 40 s)")
    p.add_argument("--record-dir", default="demo-recordings", help="where the recording goes")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("evaluate", help="both estimators on a scenario grid, through the real pipeline")
    p.add_argument("--quick", action="store_true", help="a small corner of the grid (seconds, for tests)")
    p.add_argument("--noise", type=float, default=DEFAULT_NOISE_UM, help="um / urad RMS (default 10)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=24.0, help="s simulated per case (default 24)")
    p.add_argument("--jobs", type=int, default=0, help="worker processes (default: one per core)")
    p.add_argument("--config", help="monitor settings TOML")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("bench", help="print CPU cost figures")
    p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per case (default 60)")
    p.add_argument("--screens", type=int, default=10, help="screens for the daemon figure (default 10)")
    p.add_argument("--recordings", default="recordings", help="folder replayed for the replay figure")
    p.set_defaults(func=cmd_bench)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ParamsError, ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
