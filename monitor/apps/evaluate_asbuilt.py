"""``python -m monitor evaluate --as-built``: commissioning, then faults, on drawn as-built screens.

Per as-built screen (a seed of :mod:`monitor.physics.asbuilt`) and material load:
the screen runs healthy for ``commissioning_s`` + 30 s, load drifting ±12 % and
speed wandering ±0.6 %, into a pipeline with ``baseline = "learn"``. From that
commissioned state (a copy of the pipeline per case) each step fault (group ×
health, from the continuation's first sample) runs for ``fault_s``, and one
healthy continuation runs for ``healthy_s``. The same continuations also go to a
fresh pipeline that knows only the nominal model, as the monitor was before
commissioning existed. Every figure is the end-of-run summary, as replay gives it.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..constants import GROUPS, AlertKind, State
from ..physics.accelerometers import Layout
from ..physics.scenario import DEFAULT_NOISE_UM, Scenario
from ..physics.simulator import simulate
from ..pipeline.config import MonitorConfig, PipelineSettings
from ..pipeline.core import Pipeline
from ..records import Alert, Features, Output
from .argtypes import cores

__all__ = ["AsBuiltCase", "AsBuiltOutcome", "run_screen", "evaluate_as_built", "score_as_built", "format_as_built",
           "located", "error_pp"]

HEALTHS = (0.3, 0.5, 0.7, 0.85, 0.9)
LOADS = (0.9, 1.1)
LOAD_DRIFT, SPEED_WANDER = 0.12, 0.006
SID = "ab"


@dataclass(frozen=True)
class AsBuiltCase:
    seed: int  # the as-built screen
    load: float  # mean material-mass factor
    group: str | None  # None: the healthy continuation
    health: float


@dataclass(frozen=True)
class AsBuiltOutcome:
    case: AsBuiltCase
    state: str
    location: str | None
    health: float | None
    first_alert_s: float | None  # from the fault's onset
    faulty_hops: int  # hops judged faulty (a healthy screen must have none; commissioning included)
    alerts: int  # spring_fault alerts raised (commissioning included for the healthy run)
    nominal_state: str
    nominal_location: str | None
    nominal_health: float | None
    screen_s: float  # screen time of this run, s
    commissioned: bool


def _feed(p: Pipeline, blocks: Iterable[Any]) -> list[Output]:
    return [o for b in blocks for o in p.update(b)]


def _raised(outputs: list[Output]) -> list[Alert]:
    return [o for o in outputs if isinstance(o, Alert) and o.kind == AlertKind.SPRING_FAULT and o.active]


def _faulty(outputs: list[Output]) -> int:
    return sum(1 for o in outputs if isinstance(o, Features) and o.state == State.FAULTY)


def run_screen(seed: int, load: float, healths: Sequence[float] = HEALTHS, commissioning_s: float = 300.0,
               fault_s: float = 40.0, healthy_s: float = 200.0, noise_um: float = DEFAULT_NOISE_UM,
               groups: Sequence[str] = GROUPS, layout: Layout | None = None) -> list[AsBuiltOutcome]:
    """Commission one as-built screen at one load, then run every fault and a healthy continuation;
    ``layout``: seen through those accelerometers (their sensitivity errors drawn from ``seed``)."""
    cfg = MonitorConfig(pipeline=PipelineSettings(baseline="learn", commissioning_s=commissioning_s))
    p = Pipeline(cfg)
    base = Scenario(screen_id=SID, as_built=seed, mass=load, load_drift=LOAD_DRIFT, speed_wander=SPEED_WANDER,
                    noise_um=noise_um, seed=seed, duration_s=commissioning_s + 30.0,
                    accel=None if layout is None else layout.realised(seed))
    before = _feed(p, simulate(p.model, base))
    commissioned = p.snapshot(SID).baseline.calibration is not None
    t_next = base.t0 + round(base.duration_s * base.fs) / base.fs
    cases = [AsBuiltCase(seed, load, g, h) for g, h in itertools.product(groups, healths)]
    cases.append(AsBuiltCase(seed, load, None, 1.0))
    out = []
    for i, case in enumerate(cases):
        healthy = case.group is None
        cont = replace(base, t0=t_next, duration_s=healthy_s if healthy else fault_s, fault_group=case.group,
                       fault_health=case.health, seed=seed * 1000 + i + 1)
        blocks = list(simulate(p.model, cont))
        q = copy.deepcopy(p)
        outputs = _feed(q, blocks) + (before if healthy else [])
        nominal = Pipeline()
        _feed(nominal, blocks)
        s, ns = q.summary(SID), nominal.summary(SID)
        raised = _raised(outputs)
        first = min((a.time for a in raised), default=None)
        out.append(AsBuiltOutcome(case, s["state"], s["location"], s["health"],
                                  None if first is None else first - t_next, _faulty(outputs), len(raised),
                                  ns["state"], ns["location"], ns["health"],
                                  cont.duration_s + (base.duration_s if healthy else 0.0), commissioned))
    return out


def evaluate_as_built(seeds: int = 20, loads: Sequence[float] = LOADS, healths: Sequence[float] = HEALTHS,
                      jobs: int = 0, progress: Callable[[int, int], None] | None = None,
                      **kw: Any) -> list[AsBuiltOutcome]:
    """Every (seed 1..``seeds``, load) screen through :func:`run_screen`, in ``jobs`` processes."""
    screens = [(s, lo) for s in range(1, seeds + 1) for lo in loads]
    jobs = jobs or cores()
    parts: list[list[AsBuiltOutcome]] = []
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            futures = [ex.submit(run_screen, s, lo, healths, **kw) for s, lo in screens]
            for f in futures:
                parts.append(f.result())
                if progress is not None:
                    progress(len(parts), len(screens))
    else:
        for s, lo in screens:
            parts.append(run_screen(s, lo, healths, **kw))
            if progress is not None:
                progress(len(parts), len(screens))
    return [o for part in parts for o in part]


def _mean(values: Iterable[float]) -> float:
    v = list(values)
    return float(np.mean(v)) if v else math.nan


def located(o: AsBuiltOutcome, nominal: bool = False) -> bool:
    """Judged faulty at the true group (``nominal``: by the pipeline that knows only the nominal model)."""
    state, loc = (o.nominal_state, o.nominal_location) if nominal else (o.state, o.location)
    return state == State.FAULTY and loc == o.case.group


def error_pp(o: AsBuiltOutcome, nominal: bool = False) -> float:
    """|health read − true health| in percentage points (no health read: 1.0)."""
    return 100 * abs(((o.nominal_health if nominal else o.health) or 1.0) - o.case.health)


def score_as_built(outcomes: list[AsBuiltOutcome]) -> dict[str, Any]:
    """Per-health rows and overall figures for the commissioned and the nominal estimator."""
    faulty = [o for o in outcomes if o.case.group is not None]
    healthy = [o for o in outcomes if o.case.group is None]
    rows = [{"health": h, "cases": len(sel), "location_accuracy": _mean(located(o) for o in sel),
             "health_mae_pp": _mean(error_pp(o) for o in sel), "health_max_pp": max(error_pp(o) for o in sel),
             "nominal_location_accuracy": _mean(located(o, True) for o in sel),
             "nominal_health_mae_pp": _mean(error_pp(o, True) for o in sel)}
            for h in sorted({o.case.health for o in faulty}) for sel in [[o for o in faulty if o.case.health == h]]]
    judged = [o for o in faulty if o.case.health <= 0.85]
    delays = [o.first_alert_s for o in faulty if o.case.health <= 0.8]
    found = [d for d in delays if d is not None]
    overall = {
        "faulty_cases": len(faulty), "healthy_screens": len(healthy),
        "commissioned": sum(o.commissioned for o in healthy),
        "location_accuracy_to_085": _mean(located(o) for o in judged),
        "health_mae_pp": _mean(error_pp(o) for o in faulty), "health_max_pp": max(map(error_pp, faulty), default=0.0),
        "healthy_screen_hours": sum(o.screen_s for o in healthy) / 3600,
        "healthy_alerts": sum(o.alerts for o in healthy), "healthy_faulty_hops": sum(o.faulty_hops for o in healthy),
        "alerted_within_60s_to_080": _mean(d is not None and d <= 60 for d in delays),
        "median_delay_s": float(np.median(found)) if found else math.nan, "max_delay_s": max(found, default=math.nan),
        "nominal_location_accuracy_to_085": _mean(located(o, True) for o in judged),
        "nominal_health_mae_pp": _mean(error_pp(o, True) for o in faulty),
        "nominal_healthy_faulty": sum(o.nominal_state == State.FAULTY for o in healthy),
    }
    misses = [{"seed": o.case.seed, "load": o.case.load, "group": o.case.group, "health": o.case.health,
               "state": o.state, "location": o.location, "health_est": o.health}
              for o in judged if not located(o) or error_pp(o) > 3.0]
    return {"rows": rows, "overall": overall, "misses": misses}


def format_as_built(result: dict[str, Any]) -> str:
    o = result["overall"]
    lines = [f"{'health':>7} {'cases':>5} | {'commissioned: location':>22} {'MAE':>7} {'max':>7} | "
             f"{'nominal model: location':>23} {'MAE':>7}"]
    for r in result["rows"]:
        lines.append(f"{r['health']:7.2f} {r['cases']:5d} | {r['location_accuracy']:22.1%} {r['health_mae_pp']:5.2f}pp"
                     f" {r['health_max_pp']:5.2f}pp | {r['nominal_location_accuracy']:23.1%}"
                     f" {r['nominal_health_mae_pp']:5.2f}pp")
    lines += ["", f"faulty cases ({o['faulty_cases']}): location right for {o['location_accuracy_to_085']:.1%} of those "
              f"at health <= 0.85; health MAE {o['health_mae_pp']:.2f} pp, worst {o['health_max_pp']:.2f} pp",
              f"step faults to <= 0.8: alerted within 60 s in {o['alerted_within_60s_to_080']:.1%}; delay from onset "
              f"median {o['median_delay_s']:.0f} s, worst {o['max_delay_s']:.0f} s",
              f"healthy as-built screens ({o['healthy_screens']}, {o['commissioned']} commissioned, "
              f"{o['healthy_screen_hours']:.1f} screen-hours, commissioning included): {o['healthy_alerts']} "
              f"spring_fault alerts, {o['healthy_faulty_hops']} hops judged faulty",
              f"nominal model on the same cases: location {o['nominal_location_accuracy_to_085']:.1%}, health MAE "
              f"{o['nominal_health_mae_pp']:.2f} pp, {o['nominal_healthy_faulty']} healthy screens called faulty"]
    return "\n".join(lines)
