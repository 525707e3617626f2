"""``python -m monitor evaluate``: both estimators on a scenario grid, through the real pipeline.

Each case is simulated (Newmark-β, sensor noise), fed block by block to a fresh
:class:`~monitor.pipeline.Pipeline`, and judged by its end-of-run summary, as
replay would. The grid crosses every group with health 0.2…0.9, material load,
exciting force and speed; healthy screens are run over the same load, force
and speed. The model-based estimator must find the group and its health; the
paper's method (Eq. 13 and the sign rules) is scored on the same cases, its
fault call being Eq. 13 health below the warning threshold.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np

from .config import MonitorConfig
from .model import GROUPS
from .pipeline import Pipeline
from .scenario import DEFAULT_NOISE_UM, Scenario
from .simulator import simulate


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


def run_case(case: Case, duration_s: float = 24.0, config: MonitorConfig | None = None) -> Outcome:
    p = Pipeline(config)
    sc = Scenario(screen_id="eval", duration_s=duration_s, fault_group=case.group, fault_health=case.health,
                  mass=case.load, force=case.force, drive_hz=p.model.params.drive_hz * case.speed,
                  noise_um=case.noise_um, seed=case.seed)
    for b in simulate(p.model, sc):
        p.update(b)
    s = p.summary("eval")
    return Outcome(case, s["state"], s["location"], s["health"], s["health_paper"], s.get("location_paper"))


def score(outcomes: list[Outcome], warning: float) -> dict:
    """Per-health and overall figures for both estimators."""
    rows = []
    for h in sorted({o.case.health for o in outcomes}):
        sel = [o for o in outcomes if o.case.health == h]
        faulty = h < 1.0
        row = {"health": h, "cases": len(sel)}
        if faulty:
            row["model_location_accuracy"] = _mean(o.state == "faulty" and o.location == o.case.group for o in sel)
            row["model_health_mae_pp"] = 100 * _mean(abs((o.health or 1.0) - h) for o in sel)
            row["paper_location_accuracy"] = _mean(o.location_paper == o.case.group for o in sel)
            row["paper_health_mae_pp"] = 100 * _mean(abs((o.health_paper or 0.0) - h) for o in sel)
        else:
            row["model_false_alarm_rate"] = _mean(o.state == "faulty" for o in sel)
            row["model_unknown_rate"] = _mean(o.state == "unknown" for o in sel)
            row["paper_false_alarm_rate"] = _mean((o.health_paper or 0.0) < warning for o in sel)
        rows.append(row)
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


def _mean(values) -> float:
    v = list(values)
    return float(np.mean(v)) if v else math.nan


def format_table(result: dict) -> str:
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


def run(args) -> int:
    cases = grid(args.quick, args.noise, args.seed)
    cfg = MonitorConfig.load(args.config)
    t = time.monotonic()
    jobs = args.jobs or os.cpu_count() or 1
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            outcomes = list(ex.map(run_case, cases, itertools.repeat(args.duration), itertools.repeat(cfg),
                                   chunksize=4))
    else:
        outcomes = [run_case(c, args.duration, cfg) for c in cases]
    result = score(outcomes, cfg.alerts.warning)
    result["grid"] = {"cases": len(cases), "duration_s": args.duration, "noise_um": args.noise,
                      "seed": args.seed, "quick": args.quick, "wall_s": round(time.monotonic() - t, 1)}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        g = result["grid"]
        print(f"{g['cases']} cases, {g['duration_s']:g} s each, noise {g['noise_um']:g} um/urad RMS, "
              f"load 0.85-1.15, force 0.95-1.05, speed 0.98-1.02 ({g['wall_s']:.0f} s)\n")
        print(format_table(result))
        for m in result["model_misses"][:10]:
            print(f"  missed: {m}")
    return 0
