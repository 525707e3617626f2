"""``python -m monitor evaluate``: both estimators on a scenario grid, through the real pipeline.

Each case is simulated (Newmark-β, sensor noise), fed block by block to a fresh
:class:`~monitor.pipeline.core.Pipeline`, and judged by its end-of-run summary, as
replay would. The grid crosses every group with health 0.2…0.9, material load,
exciting force and speed; healthy screens are run over the same load, force
and speed. The model-based estimator must find the group and its health; the
paper's method (Eq. 13 and the sign rules) is scored on the same cases, its
fault call being Eq. 13 health below the warning threshold.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..constants import GROUPS
from ..physics.accelerometers import Layout
from ..physics.scenario import DEFAULT_NOISE_UM, Scenario
from ..physics.simulator import simulate
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from .argtypes import cores

__all__ = ["evaluate", "grid", "run_case", "score", "format_table", "format_text", "Case", "Outcome"]


@dataclass(frozen=True)
class Case:
    group: str | None
    health: float
    load: float
    force: float
    speed: float
    noise_um: float
    seed: int


@dataclass
class Outcome:
    case: Case
    state: str
    location: str | None
    health: float | None
    health_paper: float | None
    location_paper: str | None


def grid(quick: bool = False, noise_um: float = DEFAULT_NOISE_UM, seed: int = 0) -> list[Case]:
    """The evaluation grid (``quick``: a corner subset for the tests)."""
    healths = (0.2, 0.5, 0.65, 0.9) if quick else (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
    loads = (0.85, 1.15) if quick else (0.85, 1.0, 1.15)
    forces = (0.95,) if quick else (0.95, 1.05)
    speeds = (1.02,) if quick else (0.98, 1.02)
    cases = [Case(g, h, lo, f, s, noise_um, seed + i) for i, (g, h, lo, f, s) in
             enumerate(itertools.product(GROUPS, healths, loads, forces, speeds))]
    repeats = 2 if quick else 4  # healthy screens: several noise seeds per condition
    n = len(cases)
    cases += [Case(None, 1.0, lo, f, s, noise_um, seed + n + i) for i, (lo, f, s, _) in
              enumerate(itertools.product(loads, forces, speeds, range(repeats)))]
    return cases


def run_case(case: Case, duration_s: float = 24.0, config: MonitorConfig | None = None,
             layout: Layout | None = None) -> Outcome:
    """One case through a fresh pipeline; ``layout``: seen through those accelerometers."""
    p = Pipeline(config)
    sc = Scenario(screen_id="eval", duration_s=duration_s, fault_group=case.group, fault_health=case.health,
                  mass=case.load, force=case.force, drive_hz=p.model.params.drive_hz * case.speed,
                  noise_um=case.noise_um, seed=case.seed, accel=layout)
    for b in simulate(p.model, sc):
        p.update(b)
    s = p.summary("eval")
    return Outcome(case, s["state"], s["location"], s["health"], s["health_paper"], s.get("location_paper"))


def score(outcomes: list[Outcome], warning: float) -> dict[str, Any]:
    """Per-health and overall figures for both estimators."""
    rows = [_row(h, [o for o in outcomes if o.case.health == h], warning)
            for h in sorted({o.case.health for o in outcomes})]
    faulty = [o for o in outcomes if o.case.health < 1.0]
    healthy = [o for o in outcomes if o.case.health >= 1.0]
    overall = {
        "model_location_accuracy": _mean(o.state == "faulty" and o.location == o.case.group for o in faulty),
        "model_health_mae_pp": 100 * _mean(abs((o.health or 1.0) - o.case.health) for o in faulty),
        "model_false_alarms": sum(o.state == "faulty" for o in healthy),
        "paper_location_accuracy": _mean(o.location_paper == o.case.group for o in faulty),
        "paper_health_mae_pp": 100 * _mean(abs((o.health_paper or 0.0) - o.case.health) for o in faulty),
        "paper_false_alarms": sum((o.health_paper or 0.0) < warning for o in healthy),
        "faulty_cases": len(faulty), "healthy_cases": len(healthy),
    }
    misses = [asdict(o.case) | {"state": o.state, "location": o.location, "health_est": o.health}
              for o in faulty if not (o.state == "faulty" and o.location == o.case.group)]
    return {"rows": rows, "overall": overall, "model_misses": misses}


def _row(h: float, sel: list[Outcome], warning: float) -> dict[str, Any]:
    """The figures of the cases at one health (1.0: the healthy screens)."""
    row: dict[str, Any] = {"health": h, "cases": len(sel)}
    if h < 1.0:
        row["model_location_accuracy"] = _mean(o.state == "faulty" and o.location == o.case.group for o in sel)
        row["model_health_mae_pp"] = 100 * _mean(abs((o.health or 1.0) - h) for o in sel)
        row["paper_location_accuracy"] = _mean(o.location_paper == o.case.group for o in sel)
        row["paper_health_mae_pp"] = 100 * _mean(abs((o.health_paper or 0.0) - h) for o in sel)
    else:
        row["model_false_alarm_rate"] = _mean(o.state == "faulty" for o in sel)
        row["model_unknown_rate"] = _mean(o.state == "unknown" for o in sel)
        row["paper_false_alarm_rate"] = _mean((o.health_paper or 0.0) < warning for o in sel)
    return row


def _mean(values: Iterable[float]) -> float:
    v = list(values)
    return float(np.mean(v)) if v else math.nan


def format_table(result: dict[str, Any]) -> str:
    o = result["overall"]
    lines = [f"{'health':>7} {'cases':>5} | {'model: location':>15} {'health MAE':>10} | "
             f"{'paper: location':>15} {'health MAE':>10}"]
    for r in result["rows"]:
        if "model_location_accuracy" in r:
            lines.append(f"{r['health']:7.2f} {r['cases']:5d} | {r['model_location_accuracy']:15.1%} "
                         f"{r['model_health_mae_pp']:8.2f}pp | {r['paper_location_accuracy']:15.1%} "
                         f"{r['paper_health_mae_pp']:8.2f}pp")
        else:
            lines.append(f"{'healthy':>7} {r['cases']:5d} | false alarms {r['model_false_alarm_rate']:6.1%}"
                         f" (unknown {r['model_unknown_rate']:.0%})     | false alarms "
                         f"{r['paper_false_alarm_rate']:6.1%}")
    lines += ["", f"all faulty cases ({o['faulty_cases']}): model location {o['model_location_accuracy']:.1%}, "
              f"health MAE {o['model_health_mae_pp']:.2f} pp; paper location {o['paper_location_accuracy']:.1%}, "
              f"health MAE {o['paper_health_mae_pp']:.2f} pp",
              f"healthy cases ({o['healthy_cases']}): model false alarms {o['model_false_alarms']}, "
              f"paper false alarms {o['paper_false_alarms']} (Eq. 13 health below the warning threshold)"]
    return "\n".join(lines)


def evaluate(quick: bool = False, noise_um: float = DEFAULT_NOISE_UM, seed: int = 0, duration_s: float = 24.0,
             jobs: int = 0, config: MonitorConfig | None = None,
             progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Run the grid (``jobs`` worker processes, 0: one per core) and score it; ``progress(cases done,
    cases)`` after each case."""
    cases = grid(quick, noise_um, seed)
    cfg = config or MonitorConfig()
    t = time.monotonic()
    jobs = jobs or cores()
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            outcomes = _collect(ex.map(run_case, cases, itertools.repeat(duration_s), itertools.repeat(cfg),
                                       chunksize=4), len(cases), progress)
    else:
        outcomes = _collect((run_case(c, duration_s, cfg) for c in cases), len(cases), progress)
    result = score(outcomes, cfg.alerts.warning)
    result["grid"] = {"cases": len(cases), "duration_s": duration_s, "noise_um": noise_um,
                      "seed": seed, "quick": quick, "wall_s": round(time.monotonic() - t, 1)}
    return result


def _collect(runs: Iterable[Outcome], n: int, progress: Callable[[int, int], None] | None) -> list[Outcome]:
    outcomes = []
    for outcome in runs:
        outcomes.append(outcome)
        if progress is not None:
            progress(len(outcomes), n)
    return outcomes


def format_text(result: dict[str, Any]) -> str:
    """The grid line, the table and the first misses, as the command prints them."""
    g = result["grid"]
    lines = [f"{g['cases']} cases, {g['duration_s']:g} s each, noise {g['noise_um']:g} um/urad RMS, "
             f"load 0.85-1.15, force 0.95-1.05, speed 0.98-1.02 ({g['wall_s']:.0f} s)\n", format_table(result)]
    lines += [f"  missed: {m}" for m in result["model_misses"][:10]]
    return "\n".join(lines)
