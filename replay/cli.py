"""``python -m replay FILE.mcap [FILE…]``, ``python -m replay tune RECORDINGS…`` and
``python -m replay commission FILE.mcap… --state-dir DIR``."""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

from monitor.apps.argtypes import Parser, cores, integer, number, screen_id, path as path_type
from monitor.apps.outputs import check_folder, check_output, recording_paths, write_atomic
from monitor.apps.cli_common import add_zenoh_options, open_session, run_main
from monitor.apps.dashboard_cli import add_http_option, open_dashboard
from monitor.errors import MonitorError

from .dashboard import fan_out, serve_until_interrupted

__all__ = ["main", "replay_parser", "tune_parser", "commission_parser", "EXIT_NOTHING"]

PLOT_NAMES = ("*-health.png", "*-signals.png", "*-ellipses.png")  # what replay/plots.py writes
EXIT_NOTHING = 1  # nothing usable in the recordings, or they cannot support a choice


def replay_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m replay", description="Replay MCAP recordings through the "
                                "monitor's pipeline. See also: python -m replay tune --help")
    p.add_argument("files", type=path_type, nargs="+",
                   help="MCAP recordings (one stream, in this order), or folders of them (by name)")
    p.add_argument("--json", action="store_true", help="JSON Lines of the contract: alerts, then summaries")
    p.add_argument("--out", type=path_type, help="write the features and alerts to this MCAP file")
    p.add_argument("--force", action="store_true", help="replace an existing --out file (never an input) "
                                                        "and existing plots in --plot DIR")
    p.add_argument("--plot", type=path_type, metavar="DIR", help="write PNG plots per screen into DIR")
    p.add_argument("--config", type=path_type, help="monitor settings TOML (as the daemon's)")
    p.add_argument("--state-dir", type=path_type,
                   help="commissioned screens' baselines (read, never written; with baseline = \"learn\")")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--jobs", type=integer(lo=0, hi=256), default=0,
                   help="processes sharing the screens (default 0: one per core; --plot and --http use one)")
    p.add_argument("--publish", action="store_true", help="re-publish the blocks over Zenoh instead")
    p.add_argument("--speed", type=number(lo=0), default=1.0, help="with --publish: x real time (0: at once)")
    add_zenoh_options(p)
    add_http_option(p)
    return p


def tune_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m replay tune", description="Sweep alert settings on "
                                "recordings with scenario metadata (ground truth).")
    p.add_argument("recordings", type=path_type, nargs="+", help="MCAP files or folders of them")
    p.add_argument("--config", type=path_type, help="starting settings TOML (pipeline and decision are kept)")
    p.add_argument("--out", type=path_type, default="tuned-alerts.toml",
                   help="the chosen settings (default tuned-alerts.toml)")
    p.add_argument("--png", type=path_type, default="tuned-tradeoff.png",
                   help="trade-off plot (default tuned-tradeoff.png)")
    p.add_argument("--top", type=integer(lo=1), default=12, help="rows of the trade-off table")
    p.add_argument("--json", action="store_true")
    p.add_argument("--force", action="store_true", help="replace existing --out / --png files")
    return p


def commission_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m replay commission", description="Commission screens from a "
                                "recording of healthy running; save their learned baselines for the daemon.")
    p.add_argument("files", type=path_type, nargs="+",
                   help="MCAP recordings (one stream, in this order), or folders of them (by name)")
    p.add_argument("--state-dir", type=path_type, required=True,
                   help="where the learned baselines go (the daemon's --state-dir)")
    p.add_argument("--screen", action="append", type=screen_id,
                   help="only this screen (repeatable; default: every screen)")
    p.add_argument("--config", type=path_type, help="monitor settings TOML (commissioning_s and the rest)")
    return p


def run_commission(args: argparse.Namespace) -> int:
    from monitor.pipeline.config import MonitorConfig

    from .commission import commission
    from .replay import terminal_progress

    files = recording_paths(args.files)
    check_folder(args.state_dir, "--state-dir")
    show = terminal_progress("commission")
    screens = list(dict.fromkeys(args.screen)) if args.screen else None  # one given twice is commissioned once
    results, warnings = commission(files, args.state_dir, MonitorConfig.load(args.config), screens, show)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    for r in results:
        print(f"{r.screen_id}: {r.message}" + (f" -> {r.path}" if r.path else ""))
    if not results:
        print("error: no screen in the recording", file=sys.stderr)
    return 0 if results and all(r.ok for r in results) else 1


def run_publish(args: argparse.Namespace) -> int:
    from .publish import republish

    with open_session(args) as session:
        n, skipped = republish(session, args.files, args.speed)
    for why in skipped:
        print(f"warning: {why}: skipped, the other recordings published", file=sys.stderr)
    print(f"published {n.describe()}", file=sys.stderr)  # e.g. "20 blocks, no subscriber was listening"
    return 1 if n.nobody else 0


def check_plots(directory: str, force: bool, inputs: list[str]) -> None:
    """Refuse a --plot folder that is a file, holds an input under a plot's name (always), or holds plots of an
    earlier replay (unless ``force``)."""
    d = check_folder(directory, "--plot")
    earlier = sorted(p.name for pattern in PLOT_NAMES for p in d.glob(pattern)) if d.is_dir() else []
    named = [p for p in inputs if Path(p).resolve().parent == d.resolve() and Path(p).name in earlier]
    if named:
        raise MonitorError(f"--plot {directory}: the input {named[0]} has a plot's name there; choose another folder")
    if earlier and not force:
        raise MonitorError(f"--plot {directory} already holds plots ({earlier[0]}, ...); use --force to replace them")


def run_replay(args: argparse.Namespace) -> int:
    from monitor.pipeline.config import MonitorConfig

    from .replay import replay, terminal_progress
    from .report import json_lines, nothing_usable, text_report, warnings_of

    given, args.files = args.files, recording_paths(args.files)  # folders expanded
    read = [*given, *args.files, *([args.config] if args.config else [])]  # never overwritten, --force or not
    out = check_output(args.out, "--out", read, args.force) if args.out else None
    if args.plot:
        check_plots(args.plot, args.force, read)
    if args.publish:
        if args.http:
            raise MonitorError("--http shows replay's own analysis, not --publish (run the monitor with --http)")
        return run_publish(args)
    cfg = MonitorConfig.load(args.config)
    capture = None
    if args.plot:
        from .plots import SignalCapture

        capture = SignalCapture()
    dash = open_dashboard(args.http, cfg, live=False) if args.http else None
    on_block, on_outputs = fan_out([s for s in (capture, dash) if s is not None])
    show = None if args.quiet else terminal_progress("replay")
    store = None
    if args.state_dir:
        from monitor.io.baseline_store import BaselineFiles

        if cfg.pipeline.baseline != "learn":
            raise MonitorError(f"--state-dir {args.state_dir} is read only with [pipeline] baseline = \"learn\" "
                               "in --config (without it the screens are judged against the model)")
        if not Path(args.state_dir).is_dir():
            raise MonitorError(f"--state-dir {args.state_dir} is not a folder of baselines")

        store = BaselineFiles(args.state_dir, read_only=True)
    result = replay(args.files, cfg, on_block, on_outputs, show, store, jobs=args.jobs or cores())
    empty = nothing_usable(result)
    if empty is not None:
        for w in result.file_warnings():  # a file damaged or cut short says how (the error counts rejections)
            print(f"warning: {w}", file=sys.stderr)
        print(f"error: {empty}", file=sys.stderr)
        return EXIT_NOTHING
    if out is not None:
        from monitor.io.recorder import Recorder, record_outputs

        with Recorder(out, atomic=True) as rec:
            record_outputs(rec, result.prefix, sorted([*result.features, *result.alerts], key=lambda o: o.time))
    if args.json:
        print("\n".join(json_lines(result)))
        for w in warnings_of(result):
            print(f"warning: {w}", file=sys.stderr)
    else:
        print(text_report(result))
    if capture is not None:
        from .plots import write_plots

        for path in write_plots(result, capture, args.plot):
            print(f"wrote {path}", file=sys.stderr)
    if dash is not None:
        serve_until_interrupted(dash)
    return 0


def run_tune(args: argparse.Namespace) -> int:
    from monitor.pipeline.config import MonitorConfig

    from .replay import terminal_progress
    from .tune import CannotTune, format_tuning, json_safe, load, plot_tradeoff, tune

    started = time.monotonic()
    paths = recording_paths(args.recordings, "recordings")
    read = [*args.recordings, *paths, *([args.config] if args.config else [])]
    out = check_output(args.out, "--out", read, args.force)
    png = check_output(args.png, "--png", [*read, out], args.force)
    if png.suffix.lower() != ".png":
        raise MonitorError(f"--png {args.png}: the trade-off plot is a PNG; give a name ending in .png")
    for f, option in ((out, "--out"), (png, "--png")):
        check_folder(f.parent, option)
    cfg = MonitorConfig.load(args.config)
    screens, notes = load(paths, cfg, terminal_progress("tune"))
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    try:
        t = tune(screens, cfg)
    except CannotTune as exc:
        print(f"error: cannot tune: {exc}", file=sys.stderr)
        return EXIT_NOTHING
    for f in (out, png):  # as simulate and replay, a missing folder is made
        f.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, lambda tmp: tmp.write_text(t.config.to_toml()))
    write_atomic(png, lambda tmp: plot_tradeoff(t.rows, t.chosen, tmp))
    if args.json:
        doc = {"chosen": t.chosen, "current": t.current, "rows": t.rows, "screens": len(t.screens)}
        print(json.dumps(json_safe(doc), indent=2, allow_nan=False))
        return 0
    print(format_tuning(t, cfg.alerts, time.monotonic() - started, args.top))
    print(f"wrote {out} (use: --config {out}) and {png}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # rejected blocks are counted in the report; one log line each would bury it
    logging.getLogger("monitor.pipeline").setLevel(logging.ERROR)
    if argv and argv[0] == "tune":
        args = tune_parser().parse_args(argv[1:])
        return run_main(lambda: run_tune(args))
    if argv and argv[0] == "commission":
        args = commission_parser().parse_args(argv[1:])
        return run_main(lambda: run_commission(args))
    args = replay_parser().parse_args(argv)
    return run_main(lambda: run_replay(args))
