"""``python -m monitor``: paper | simulate | run | router | commission | status | watch | demo | evaluate | bench.

Each command parses its options, calls the library and prints; errors end as
one line ``error: ...`` with exit code 2 (:func:`~monitor.apps.cli_common.run_main`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from typing import TYPE_CHECKING, cast

from ..errors import ModelError, MonitorError
from ..io.codec import ENCODINGS
from ..io.contract import DEFAULT_PREFIX
from ..physics.params import load_params
from ..physics.scenario import DEFAULT_NOISE_UM, Scenario
from .argtypes import LOG_LEVELS, MAX_MB, Parser, integer, key_segment, number, path, screen_id, screens_expr
from .cli_checks import add_checks
from .dashboard_cli import add_http_option
from .run_workers import add_intake_options, add_raw_options
from .security_config import add_security_config
from .sim_args import check_drive, check_encoding, scenarios_from_args
from .outputs import check_folder, check_output
from .progress import terminal_progress
from .router import add_router
from .status import add_status
from .cli_common import add_zenoh_options, open_session, run_main, session_from_args, setup_logging
from .cli_views import add_view_options, open_views

if TYPE_CHECKING:
    from ..physics.model import ScreenModel

__all__ = ["main", "build_parser"]


def _model(args: argparse.Namespace) -> ScreenModel:
    from ..physics.model import ScreenModel

    path = getattr(args, "screen_params", None)
    if path is None:
        return ScreenModel()
    try:
        return ScreenModel(load_params(path))
    except ModelError as exc:
        raise ModelError(f"screen file {path}: {exc}") from None


def cmd_paper(args: argparse.Namespace) -> int:
    from ..diagnosis.reproduce import reproduce
    from .paper_report import format_report

    r = reproduce(_model(args))
    print(json.dumps(r, indent=2) if args.json else format_report(r))
    return 0


def _fleet_alone(args: argparse.Namespace) -> None:
    """A fleet file sets every screen's scenario: a scenario option beside it would be silently ignored."""
    if not args.fleet:
        return
    scenario, typed = argparse.ArgumentParser(add_help=False), argparse.ArgumentParser(add_help=False)
    _add_sim_options(scenario)
    _add_simulate_options(typed)  # all of them, so that an abbreviation (--dur, --speed) resolves as it did
    unset = type("Unset", (list,), {})()  # a list: an append action copies its default
    typed.set_defaults(**dict.fromkeys(vars(typed.parse_args([])), unset))  # what the command line gave is set
    got = vars(typed.parse_known_args(getattr(args, "argv", []))[0])  # main()'s; parsed elsewhere: none
    kept = ("fleet", "accel", "screen_params")  # the layout and the screen apply to the fleet's screens
    given = [k for k in vars(scenario.parse_args([])) if k not in kept and got[k] is not unset]
    if given:
        raise MonitorError(f"--{given[0].replace('_', '-')} cannot be given with --fleet, which sets every "
                           f"screen's scenario: put it in {args.fleet} ([defaults] or a [[screen]])")


def cmd_simulate(args: argparse.Namespace) -> int:
    from .simulate import publish_live, write_simulation

    _fleet_alone(args)

    read = [p for p in (args.fleet, args.accel, args.screen_params) if p and p != "corners"]  # never overwritten
    out = check_output(args.out, "--out", read, force=args.overwrite, force_flag="--overwrite") if args.out else None
    scenarios = scenarios_from_args(args)
    model = _model(args)
    check_drive(scenarios, model, "--drive-hz" if not args.fleet else f"drive_hz in {args.fleet}")
    if args.t0 is None:  # screens that do not set their own t0 start now
        now = round(time.time(), 3)
        scenarios = [replace(s, t0=now) if s.t0 == Scenario.t0 else s for s in scenarios]
    check_encoding(scenarios, args.encoding)
    if out is not None:
        n = write_simulation(model, scenarios, out, args.prefix, terminal_progress("simulate"), args.encoding)
        print(f"wrote {n} blocks of {len(scenarios)} screen(s) to {args.out}", file=sys.stderr)
        return 0
    ids = ", ".join(sc.screen_id for sc in scenarios)
    kind = "accel" if any(sc.accel is not None for sc in scenarios) else "centroid"
    print(f"publishing {ids} on {args.prefix}/<id>/{kind} at {args.speed:g}x real time ({args.encoding})",
          file=sys.stderr)
    n = publish_live(session_from_args(args), model, scenarios, args.prefix, args.speed, args.encoding)
    print(f"published {n.describe()}", file=sys.stderr)  # e.g. "20 blocks, no subscriber was listening"
    return 1 if n.nobody else 0


def cmd_run(args: argparse.Namespace) -> int:
    import signal
    import threading

    from ..live.serve import serve
    from ..live.transport import FAILOVER_LEASE_S, probe_router, set_lease
    from ..pipeline.config import MonitorConfig
    from .run_workers import check_workers, daemon_options, worker_main

    setup_logging(args.log_level)
    cfg = MonitorConfig.load(args.config)
    if args.workers > 1:
        check_workers(args)
    if args.state_dir:
        check_folder(args.state_dir, "--state-dir")
    elif cfg.pipeline.baseline == "learn":
        print('warning: baseline = "learn" without --state-dir: learned baselines will not be kept '
              "after the monitor stops", file=sys.stderr)
    if not args.no_record:
        check_folder(args.record_dir, "--record-dir")
    opts = daemon_options(args)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    conf = session_from_args(args, serve=True)
    if args.failover:
        set_lease(conf, FAILOVER_LEASE_S)
    with open_views(args, cfg, opts.evict_after_s) as views:
        if args.workers > 1:
            from ..live.workers import serve_workers
            if args.mode == "client":  # the parent is a router (it retries): a client needs one now
                probe_router(conf)

            serve_workers(conf, args.workers, worker_main, (args,), stop, args.duration, args.prefix, views)
            return 0
        mon = serve(conf, cfg, opts, stop, args.duration, views)
    for line in mon.summary_lines():
        print(line)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .demo import format_ending, run_demo

    setup_logging("ERROR")  # the demo prints alerts itself
    record_dir = check_folder(args.record_dir, "--record-dir")
    result = run_demo(args.duration, args.speed, record_dir, lambda line: print(line, flush=True))
    print(format_ending(result, record_dir))
    return 0


def cmd_commission(args: argparse.Namespace) -> int:
    """Ask the running monitor to commission one screen afresh (after a spring replacement)."""
    from ..io.contract import key

    with open_session(args) as session:
        replies = list(session.get(key(args.prefix, args.screen, "commission"), timeout=args.timeout))
    for r in replies:
        if r.ok is not None:
            print(r.ok.payload.to_string())
            return 0
        print(f"error: {r.err.payload.to_string() if r.err is not None else 'no answer'}", file=sys.stderr)
        return 1
    print(f"error: no monitor answered on {args.prefix}/{args.screen}/commission within {args.timeout:g} s",
          file=sys.stderr)
    return 1


def _add_sim_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--screen", action="append", type=screen_id, help="screen id (repeatable); default s1")
    p.add_argument("--fleet", type=path, help="TOML fleet file: one scenario per screen (overrides the options below)")
    p.add_argument("--fault", help="GROUP:HEALTH, e.g. B:0.65")
    p.add_argument("--onset", type=number(lo=0), default=0.0, help="s: the step fault appears here (default 0)")
    p.add_argument("--degrade", help="START:END s: health falls linearly from 1 to the fault's value")
    p.add_argument("--clear", type=number(lo=0), help="s: the fault is repaired here")
    p.add_argument("--mass", type=number(lo=0, hi=10), default=1.0, help="material-mass factor (x m2, default 1)")
    p.add_argument("--load-drift", type=number(lo=0, hi=0.5), nargs="?", const=0.1, default=0.0,
                   help="slow random load variation, fraction of m2 (default off; bare flag: 0.1)")
    p.add_argument("--force", type=number(lo=0, hi=10, lo_open=True), default=1.0, help="exciting-force factor (default 1)")
    p.add_argument("--drive-hz", type=number(lo=0, lo_open=True), help="exciter frequency, Hz (default: the screen's 16.167)")
    p.add_argument("--ramp", type=number(lo=0, hi=86400), default=0.0, help="start-up ramp duration, s (default 0: running)")
    p.add_argument("--noise", type=number(lo=0, hi=1e6), default=DEFAULT_NOISE_UM,
                   help=f"white noise, um RMS on x,y,z and urad RMS on angles (default {DEFAULT_NOISE_UM:g})")
    p.add_argument("--duration", type=number(lo=0, hi=86400, lo_open=True), default=60.0, help="s (default 60)")
    p.add_argument("--fs", type=number(lo=50, hi=100_000), default=1000.0, help="sampling rate, Hz (default 1000)")
    p.add_argument("--block", type=integer(1, 10_000), default=100, help="samples per block (default 100)")
    p.add_argument("--seed", type=integer(lo=0), default=0)
    p.add_argument("--t0", type=number(lo=946684800, hi=4102444800), help="UNIX time of the first sample (default: now)")
    p.add_argument("--screen-params", type=path, help="TOML file describing another screen (default: Table 1)")
    p.add_argument("--as-built", type=integer(0, 2**32 - 1), metavar="SEED",
                   help="an as-built screen drawn from SEED (tolerances of springs, inertia, exciter, sensors; "
                        "material on a deck); several --screen get SEED, SEED+1, ...")
    p.add_argument("--speed-wander", type=number(lo=0, hi=0.049), help="slow random exciter-speed variation, fraction (e.g. 0.006)")
    p.add_argument("--accel", type=path, metavar="LAYOUT",
                   help="accelerometers as mounted instead of the centroid: a layout TOML "
                        "(README: Accelerometers) or 'corners' (four at the side plates' corners); AccelBlocks on <id>/accel")


def _add_simulate_options(p: argparse.ArgumentParser) -> None:
    """``simulate``'s options: the scenario's, then where the blocks go."""
    _add_sim_options(p)
    p.add_argument("--out", type=path, help="write an MCAP recording as fast as possible, no network")
    p.add_argument("--overwrite", action="store_true", help="with --out: replace an existing file")
    p.add_argument("--prefix", default=DEFAULT_PREFIX, type=key_segment, help="key prefix (default screens)")
    p.add_argument("--speed", type=number(lo=0), default=1.0, help="live: x real time (default 1; 0: no pacing)")
    p.add_argument("--encoding", choices=ENCODINGS, default="json",
                   help="CentroidBlock encoding, live and --out (default json, the contract's; protobuf: "
                        "vibscreen.CentroidBlock, README: Encodings)")
    add_zenoh_options(p)


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("run", help="the monitor daemon: subscribe, analyse, alert, publish, record")
    add_zenoh_options(p, serve=True)
    p.add_argument("--prefix", default=DEFAULT_PREFIX, type=key_segment, help="key prefix (default screens)")
    p.add_argument("--config", type=path, help="monitor settings TOML (see README); default: built-in")
    p.add_argument("--record-dir", type=path, default="monitor-recordings",
                   help="MCAP folder (default monitor-recordings)")
    p.add_argument("--no-record", action="store_true", help="do not record")
    p.add_argument("--rotate-mb", type=number(lo=1, hi=MAX_MB), default=256.0, help="start a new file past this size (default 256)")
    p.add_argument("--rotate-min", type=number(lo=0, lo_open=True), default=60.0, help="start a new file after this long (default 60)")
    p.add_argument("--state-dir", type=path, help="folder for learned baselines (with baseline = \"learn\")")
    p.add_argument("--summary-every", type=number(lo=0, lo_open=True), default=30.0, help="s between health summary lines")
    p.add_argument("--duration", type=number(lo=0, lo_open=True), help="stop after this many seconds (default: run until signalled)")
    p.add_argument("--evict-after", type=number(lo=0, lo_open=True), default=3600.0,
                   help="s of silence before a screen is forgotten (default 3600)")
    add_intake_options(p)
    p.add_argument("--screens", default="*", type=screens_expr, metavar="KEYEXPR",
                   help="serve only these screens: a Zenoh key expression for the id, e.g. 'north-$*' (default *)")
    add_raw_options(p)
    p.add_argument("--failover", action="store_true",
                   help="one of an active/standby group: daemons with the same --screens elect one active "
                        "(Zenoh liveliness); a standby analyses silently and takes over when it goes")
    p.add_argument("--workers", type=integer(1, 64), default=1, metavar="N",
                   help="analyse in N processes behind this one's Zenoh router, screens split by the id's "
                        "last character (default 1; 2 on a 2-core machine uses both cores)")
    p.add_argument("--log-level", default="INFO", type=str.upper, choices=LOG_LEVELS)
    add_http_option(p)
    add_view_options(p)
    p.set_defaults(func=cmd_run)


def _add_commission(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("commission", help="restart a screen's commissioning in the running monitor")
    p.add_argument("screen", type=screen_id, help="screen id")
    p.add_argument("--prefix", default=DEFAULT_PREFIX, type=key_segment, help="key prefix (default screens)")
    p.add_argument("--timeout", type=number(lo=0, lo_open=True), default=5.0, help="s to wait for the monitor (default 5)")
    add_zenoh_options(p)
    p.set_defaults(func=cmd_commission)


def build_parser() -> argparse.ArgumentParser:
    ap = Parser(prog="python -m monitor", description=__doc__.split("\n")[0])
    sub = cast("argparse._SubParsersAction[argparse.ArgumentParser]",
               ap.add_subparsers(dest="command", required=True))

    p = sub.add_parser("paper", help="the model beside the paper's tables")
    p.add_argument("--json", action="store_true", help="one JSON object instead of tables")
    p.add_argument("--screen-params", type=path, help="TOML file describing another screen")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("simulate", help="simulated sensor: to an MCAP file (--out) or over Zenoh")
    _add_simulate_options(p)
    p.set_defaults(func=cmd_simulate)

    _add_run(sub)
    p = sub.add_parser("demo", help="simulated screens -> live monitor over Zenoh, alerts, recording")
    p.add_argument("--duration", type=number(lo=0, hi=86400, lo_open=True), default=150.0, help="s of screen time (default 150)")
    p.add_argument("--speed", type=number(lo=0, lo_open=True), default=4.0, help="x real time (default 4: under 40 s)")
    p.add_argument("--record-dir", type=path, default="demo-recordings", help="where the recording goes")
    p.set_defaults(func=cmd_demo)
    add_checks(sub)
    _add_commission(sub)
    add_status(sub)
    add_security_config(sub)
    add_router(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    args.argv = argv  # what was typed: an option given at its default value is still given (_fleet_alone)
    return run_main(lambda: int(args.func(args)))
