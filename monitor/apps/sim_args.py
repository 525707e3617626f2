"""``monitor simulate``'s screens from its options: a fleet file or ``--screen``s, an accelerometer layout."""

from __future__ import annotations

import argparse
from dataclasses import replace

from ..errors import MonitorError
from ..user_files import read_user_text
from ..physics.accelerometers import Layout, default_layout, parse_layout
from ..physics.fleet import parse_fleet, scenario_from
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario

__all__ = ["scenarios_from_args", "check_drive", "check_encoding", "load_layout"]


def scenarios_from_args(args: argparse.Namespace) -> list[Scenario]:
    """The simulated screens: a fleet file, or one scenario per ``--screen``; ``--accel``: all of them
    seen through that accelerometer layout."""
    scenarios = _scenarios(args)
    layout = load_layout(args.accel) if getattr(args, "accel", None) else None
    return [replace(sc, accel=layout) for sc in scenarios] if layout else scenarios


def _scenarios(args: argparse.Namespace) -> list[Scenario]:
    if args.fleet:
        return parse_fleet(read_user_text(args.fleet, f"--fleet {args.fleet}"), args.fleet)
    base = {"duration_s": args.duration, "fs": args.fs, "block": args.block, "mass": args.mass,
            "load_drift": args.load_drift, "force": args.force, "ramp_s": args.ramp,
            "noise_um": args.noise, "onset_s": args.onset, "drive_hz": args.drive_hz}
    optional = {"fault": args.fault, "degrade": args.degrade, "clear_s": args.clear, "t0": args.t0,
                "speed_wander": args.speed_wander}
    base.update({k: v for k, v in optional.items() if v is not None and v != ""})
    ids = args.screen or ["s1"]
    dup = sorted({sid for sid in ids if ids.count(sid) > 1})
    if dup:
        raise MonitorError(f"--screen {dup[0]} is given twice: each screen needs its own id")
    as_built = {} if args.as_built is None else {"as_built": args.as_built}
    return [scenario_from({**base, "screen_id": sid, "seed": args.seed + i,
                           **{k: v + i for k, v in as_built.items()}}) for i, sid in enumerate(ids)]


def load_layout(path: str) -> Layout:
    """``--accel``: ``corners`` (four sensors at (±2.2, 0.2, ±1.5) m) or a layout TOML file."""
    if path == "corners":
        return default_layout()
    return parse_layout(read_user_text(path, f"--accel {path}"), path)


def check_drive(scenarios: list[Scenario], model: ScreenModel, option: str) -> None:
    """An exciter speed within +-50 % of the screen's nominal (beyond it the model does not hold)."""
    nominal = model.params.drive_hz
    for sc in scenarios:
        if sc.drive_hz is not None and not 0.5 * nominal <= sc.drive_hz <= 1.5 * nominal:
            raise MonitorError(f"{option} {sc.drive_hz:g} is more than 50 % from the screen's nominal "
                               f"{nominal:.3f} Hz")


def check_encoding(scenarios: list[Scenario], encoding: str) -> None:
    """``--encoding protobuf`` is for CentroidBlocks: AccelBlocks (``--accel``) are JSON only."""
    if encoding != "json" and any(sc.accel is not None for sc in scenarios):
        raise MonitorError(f"--encoding {encoding}: AccelBlocks (--accel) are json only")
