"""``python -m monitor evaluate`` and ``bench``: the commands that check the monitor, not run it."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from ..errors import MonitorError
from ..io.codec import ENCODINGS
from ..physics.scenario import DEFAULT_NOISE_UM
from .argtypes import integer, number, path
from .progress import terminal_progress

__all__ = ["add_checks"]


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ..pipeline.config import MonitorConfig
    from .evaluate import evaluate, format_text

    if args.as_built:
        return _evaluate_as_built(args)
    cfg = MonitorConfig.load(args.config)
    p = cfg.pipeline
    if args.duration < p.window_s + p.hop_s:  # else every case ends unknown, and would be scored as a verdict
        raise MonitorError(f"--duration {args.duration:g} s is shorter than one window and a hop ({p.window_s:g} s + "
                           f"{p.hop_s:g} s): no case could be judged")
    if args.accel:
        from .evaluate_accel import evaluate_accel, format_accel

        layout, name = _layout(args)
        res = evaluate_accel(args.quick, layout, args.duration, args.jobs, cfg,
                             terminal_progress("evaluate --accel: runs"), name)
        print(json.dumps(res, indent=2) if args.json else format_accel(res))
        return 0
    result = evaluate(args.quick, args.noise, args.seed, args.duration, args.jobs, cfg,
                      terminal_progress("evaluate: cases"))
    print(json.dumps(result, indent=2) if args.json else format_text(result))
    return 0


def _evaluate_as_built(args: argparse.Namespace) -> int:
    from .evaluate_asbuilt import evaluate_as_built, format_as_built, score_as_built

    started = time.monotonic()
    kw = dict(seeds=2, loads=(1.1,), healths=(0.5, 0.85), groups=("B", "D"), commissioning_s=120.0,
              fault_s=30.0, healthy_s=60.0) if args.quick else dict(seeds=args.seeds)
    shown = terminal_progress("evaluate --as-built: screens")
    outcomes = evaluate_as_built(jobs=args.jobs, noise_um=args.noise, progress=shown, **kw)
    if args.accel:
        return _as_built_accel(args, outcomes, kw)
    result = score_as_built(outcomes)
    result["grid"] = {"seeds": kw["seeds"], "quick": args.quick, "noise_um": args.noise,
                      "wall_s": round(time.monotonic() - started, 1)}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{len(outcomes)} runs on {kw['seeds']} as-built screens: commissioning with load drifting +-12 % and "
          f"speed wandering +-0.6 %, then a step fault ({result['grid']['wall_s']:.0f} s)\n")
    print(format_as_built(result))
    for m in result["misses"][:10]:
        print(f"  over 3 pp or mislocated: {m}")
    return 0


def _as_built_accel(args: argparse.Namespace, centroid: list[Any], kw: dict[str, Any]) -> int:
    """``--as-built --accel``: the same screens through commissioned accelerometers, beside the centroid path."""
    from .evaluate_accel import compare_as_built, format_compare
    from .evaluate_asbuilt import evaluate_as_built

    layout, name = _layout(args)
    accel = evaluate_as_built(jobs=args.jobs, noise_um=args.noise, layout=layout,
                              progress=terminal_progress("evaluate --as-built --accel: screens"), **kw)
    result = compare_as_built(centroid, accel)
    print(json.dumps(result, indent=2) if args.json else format_compare(result, layout.sensitivity_error, name))
    return 0


def _layout(args: argparse.Namespace) -> tuple[Any, str]:
    """``--accel [LAYOUT]`` and ``--sensitivity-error``: the layout evaluated (its own sensor faults left out),
    and what to call it. The corners are calibrated (±0.3 %) unless told; a file keeps its own
    ``sensitivity_error`` unless told."""
    from dataclasses import replace

    import numpy as np

    from ..physics.rigid_body import observes_all
    from .evaluate_accel import CALIBRATED, without_faults
    from .sim_args import load_layout

    layout = without_faults(load_layout(args.accel))
    if not observes_all(np.array([sp.position for sp in layout.sensors])):
        raise MonitorError(f"--accel {args.accel}: its sensors cannot observe the six motions (three or more "
                           "needed, not on one line): every case would be unknown")
    err = args.sensitivity_error
    if err is None:
        err = CALIBRATED if args.accel == "corners" else layout.sensitivity_error
    name = "four corner accelerometers" if args.accel == "corners" else f"{len(layout.sensors)} accelerometers " \
        f"({args.accel})"
    return replace(layout, sensitivity_error=err), name


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import bench, format_bench

    alone = [flag for flag, given in (("--workers", args.workers != [1]), ("--views", args.views),
                                      ("--live-encoding", args.live_encoding != "json"),
                                      ("--live-no-shed", args.live_no_shed)) if given]
    if alone and not args.live:
        raise MonitorError(f"{alone[0]} is for the live load test: give --live N too")
    if args.live:
        from .bench_live import bench_live, format_live

        runs = [bench_live(n, args.live_seconds, views, w, args.live_encoding, shed) for n in args.live
                for w in args.workers for views in (False, True)[: 1 + args.views]
                for shed in (True, False)[: 1 + args.live_no_shed]]
        print("\n".join(format_live(runs)))
        return 0
    print(format_bench(bench(args.seconds, args.screens, args.recordings)))
    return 0


def _counts(text: str, what: str = "screen counts", most: int = 5000) -> list[int]:
    """``100,300,500``: counts 1..``most`` separated by commas (``--live``'s screens, ``--workers``).

    >>> _counts("1,2", "worker counts", 64)
    [1, 2]
    >>> _counts("0", "worker counts", 64)
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be worker counts 1..64 separated by commas, got '0'
    """
    try:
        counts = [int(v) for v in text.split(",")]
    except ValueError:
        counts = []
    if not counts or not all(1 <= n <= most for n in counts):
        raise argparse.ArgumentTypeError(f"must be {what} 1..{most} separated by commas, got {text!r}")
    return counts


def add_checks(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("evaluate", help="both estimators on a scenario grid, through the real pipeline")
    p.add_argument("--quick", action="store_true", help="a small corner of the grid (seconds, for tests)")
    p.add_argument("--noise", type=number(lo=0, hi=1e6), default=DEFAULT_NOISE_UM, help="um / urad RMS (default 10)")
    p.add_argument("--seed", type=integer(lo=0), default=0)
    p.add_argument("--duration", type=number(lo=0, hi=86400, lo_open=True), default=24.0, help="s simulated per case (default 24)")
    p.add_argument("--jobs", type=integer(lo=0, hi=1024), default=0, help="worker processes (default: one per core)")
    p.add_argument("--config", type=path, help="monitor settings TOML")
    p.add_argument("--json", action="store_true")
    p.add_argument("--as-built", action="store_true",
                   help="as-built screens: commissioning, then faults (see README); with --quick a corner of it")
    p.add_argument("--seeds", type=integer(lo=1), default=20, help="with --as-built: as-built screens drawn (default 20)")
    p.add_argument("--accel", nargs="?", const="corners", type=path, metavar="LAYOUT",
                   help="the accelerometer path beside the centroid path, and sensor faults: four corner sensors, or "
                        "the layout TOML given (as simulate --accel takes; its own sensor faults left out; see README)")
    p.add_argument("--sensitivity-error", type=number(lo=0, hi=0.2),
                   help="with --accel: sensitivities drawn within +-this per axis (default: 0.003, calibrated, "
                        "for the corners; a layout file's own sensitivity_error)")
    p.set_defaults(func=cmd_evaluate)


    p = sub.add_parser("bench", help="print CPU cost figures")
    p.add_argument("--seconds", type=number(lo=0, hi=86400, lo_open=True), default=60.0, help="simulated seconds per case (default 60)")
    p.add_argument("--screens", type=integer(lo=1, hi=10_000), default=10, help="screens for the daemon figure (default 10)")
    p.add_argument("--recordings", type=path, default="recordings", help="folder replayed for the replay figure")
    p.add_argument("--live", type=_counts, metavar="N[,N...]", help="instead: the live load test with N screens "
                   "streamed in real time into a recording daemon (e.g. 100,300,500)")
    p.add_argument("--live-encoding", choices=ENCODINGS, default="json",
                   help="with --live: the blocks' encoding (default json, the contract's)")
    p.add_argument("--live-seconds", type=number(lo=15, hi=3600), default=40.0, help="s per live run (default 40)")
    p.add_argument("--live-no-shed", action="store_true",
                   help="with --live: each N again with the daemon's --no-shed (overload drops blocks of every screen)")
    p.add_argument("--views", action="store_true", help="with --live: each N again with the dashboard (a page "
                   "open), the Foxglove and the OPC UA servers on")
    p.add_argument("--workers", type=lambda t: _counts(t, "worker counts", 64), default=[1], metavar="N[,N...]",
                   help="with --live: the daemon's --workers, each N screens run with each (default 1)")
    p.set_defaults(func=cmd_bench)

