"""``python -m monitor evaluate --accel``: the accelerometer path beside the centroid path, and sensor faults.

Every case of the evaluation grid (:func:`~monitor.apps.evaluate.grid`) runs
twice through a fresh pipeline: as CentroidBlocks, and as the AccelBlocks of
four corner sensors (±2.2, 0.2, ±1.5) m whose sensitivities are drawn within
``±sensitivity_error`` per axis (a new draw per case). The figures compare the
two end-of-run summaries. Then each kind of sensor fault is injected into one
sensor of a healthy screen (and of a screen whose group B is at 65 %) ``ONSET_S``
into a 60 s run: it must be named in a ``sensor_fault`` alert, with no
``spring_fault`` on the healthy screen; two dead sensors of one end leave the
other two on one line: the screen must end ``unknown``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..constants import AlertKind
from ..physics.accelerometers import Layout, default_layout
from ..physics.scenario import Scenario
from ..physics.simulator import simulate
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..records import Alert
from .argtypes import cores
from .evaluate import Case, Outcome, grid, run_case

__all__ = ["evaluate_accel", "SENSOR_FAULTS", "run_sensor_fault", "format_accel", "compare_as_built", "format_compare"]

ONSET_S = 15.0
SENSOR_FAULTS = (("dead", "feed-left"), ("flip:x", "feed-right"), ("flip:y", "discharge-left"),
                 ("swap:xy", "discharge-right"), ("gain:0.7", "feed-left"), ("loose", "feed-right"),
                 ("drift:0.3", "discharge-left"), ("missing", "discharge-right"))


def _pair(case: Case, duration_s: float, cfg: MonitorConfig, err: float) -> tuple[Outcome, Outcome]:
    return run_case(case, duration_s, cfg), run_case(case, duration_s, cfg, default_layout(sensitivity_error=err))


@dataclass(frozen=True)
class SensorFaultRun:
    fault: str
    sensor: str
    group: str | None  # the spring fault of the screen, if any
    named_after_s: float | None  # from the fault's onset to the sensor_fault naming it
    wrong_sensors: int  # other sensors named
    spring_alerts: int  # spring_fault alerts raised (a healthy screen: must be 0)
    state: str  # end-of-run summary
    location: str | None
    reason: str


def run_sensor_fault(fault: str, sensors: tuple[str, ...], group: str | None, duration_s: float = 60.0,
                     seed: int = 0) -> SensorFaultRun:
    """One screen whose sensors ``sensors`` get ``fault`` at ``ONSET_S``."""
    base = default_layout(sensitivity_error=0.003)
    layout = Layout(tuple(replace(s, fault=fault, fault_onset_s=ONSET_S) if s.name in sensors else s
                          for s in base.sensors), base.noise, base.gravity, base.sensitivity_error)
    p = Pipeline()
    sc = Scenario(screen_id="ev", duration_s=duration_s, fault_group=group, fault_health=0.65 if group else 1.0,
                  seed=seed, accel=layout)
    alerts = [o for b in simulate(p.model, sc) for o in p.update(b) if isinstance(o, Alert) and o.active]
    named = [a for a in alerts if a.kind == AlertKind.SENSOR_FAULT and a.location in sensors]
    wrong = {a.location for a in alerts if a.kind == AlertKind.SENSOR_FAULT and a.location not in sensors}
    s, latest = p.summary("ev"), p.snapshot("ev").latest
    return SensorFaultRun(fault, "+".join(sensors), group, named[0].time - sc.t0 - ONSET_S if named else None,
                          len(wrong), sum(a.kind == AlertKind.SPRING_FAULT for a in alerts), s["state"],
                          s["location"], latest.reason if latest is not None else "")


def _mean(v: Iterable[float]) -> float:
    x = list(v)
    return float(np.mean(x)) if x else math.nan


def evaluate_accel(quick: bool = False, sensitivity_error: float = 0.003, duration_s: float = 24.0, jobs: int = 0,
                   config: MonitorConfig | None = None,
                   progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """The grid on both paths and the sensor faults, in ``jobs`` processes; scored."""
    cases, cfg = grid(quick), config or MonitorConfig()
    faults: list[tuple[str, tuple[str, ...], str | None]] = [
        (f, (s,), g) for (f, s), g in itertools.product(SENSOR_FAULTS, (None, "B"))]
    faults.append(("dead", ("feed-left", "feed-right"), None))
    with ProcessPoolExecutor(jobs or cores()) as ex:
        futures: list[Future[Any]] = [ex.submit(_pair, c, duration_s, cfg, sensitivity_error) for c in cases]
        futures += [ex.submit(run_sensor_fault, f, s, g) for f, s, g in faults]
        done: list[Any] = []
        for i, fut in enumerate(futures):
            done.append(fut.result())
            if progress is not None:
                progress(i + 1, len(futures))
    pairs, runs = done[: len(cases)], done[len(cases):]
    return {"grid": {"cases": len(cases), "sensitivity_error": sensitivity_error, "quick": quick},
            "paths": _score_pairs(pairs), "sensor_faults": [r.__dict__ for r in runs]}


def _score_pairs(pairs: list[Any]) -> dict[str, Any]:
    faulty = [(c, a) for c, a in pairs if c.case.group is not None]
    healthy = [(c, a) for c, a in pairs if c.case.group is None]
    diff = [100 * abs((a.health or 1.0) - (c.health or 1.0)) for c, a in faulty]
    return {
        "same_verdict": _mean((c.state, c.location) == (a.state, a.location) for c, a in pairs),
        "health_diff_mean_pp": _mean(diff), "health_diff_max_pp": max(diff, default=0.0),
        "within_1pp": _mean(d <= 1.0 for d in diff),
        "accel_location_accuracy": _mean(a.state == "faulty" and a.location == a.case.group for _, a in faulty),
        "centroid_location_accuracy": _mean(c.state == "faulty" and c.location == c.case.group for c, _ in faulty),
        "accel_health_mae_pp": _mean(100 * abs((a.health or 1.0) - a.case.health) for _, a in faulty),
        "centroid_health_mae_pp": _mean(100 * abs((c.health or 1.0) - c.case.health) for c, _ in faulty),
        "accel_false_alarms": sum(a.state == "faulty" for _, a in healthy), "healthy_cases": len(healthy),
        "faulty_cases": len(faulty),
    }


def format_accel(result: dict[str, Any]) -> str:
    g, p = result["grid"], result["paths"]
    lines = [f"{g['cases']} grid cases on both paths; four corner accelerometers, sensitivities within "
             f"±{100 * g['sensitivity_error']:g} % per axis",
             f"  same verdict (state and group) as the centroid path: {p['same_verdict']:.1%}",
             f"  health vs the centroid path: mean {p['health_diff_mean_pp']:.2f} pp, worst "
             f"{p['health_diff_max_pp']:.2f} pp, within 1 pp in {p['within_1pp']:.1%} of {p['faulty_cases']} faulty cases",
             f"  location: accel {p['accel_location_accuracy']:.1%}, centroid {p['centroid_location_accuracy']:.1%}; "
             f"health MAE: accel {p['accel_health_mae_pp']:.2f} pp, centroid {p['centroid_health_mae_pp']:.2f} pp",
             f"  healthy screens called faulty (accel): {p['accel_false_alarms']} of {p['healthy_cases']}", "",
             f"sensor faults from {ONSET_S:g} s (named: delay of the sensor_fault naming it):"]
    for r in result["sensor_faults"]:
        named = "not named" if r["named_after_s"] is None else f"named after {r['named_after_s']:4.1f} s"
        screen = "healthy" if r["group"] is None else f"group {r['group']} at 65%"
        verdict = f"{r['state']} {r['location'] or ''}".strip()
        lines.append(f"  {r['fault']:>9} on {r['sensor']:<26} {screen:<16} {named:<18} other sensors named "
                     f"{r['wrong_sensors']}, spring alerts {r['spring_alerts']}, ends {verdict}"
                     + (f" ({r['reason']})" if r["state"] == "unknown" else ""))
    return "\n".join(lines)


def compare_as_built(centroid: list[Any], accel: list[Any]) -> dict[str, Any]:
    """The same commissioned as-built cases on both paths (:func:`~monitor.apps.evaluate_asbuilt.run_screen`)."""
    pairs = [(c, a) for c, a in zip(centroid, accel) if c.case.group is not None]
    rows = []
    for h in sorted({c.case.health for c, _ in pairs}):
        d = [100 * abs((a.health or 1.0) - (c.health or 1.0)) for c, a in pairs if c.case.health == h]
        rows.append({"health": h, "cases": len(d), "diff_mean_pp": _mean(d), "diff_max_pp": max(d),
                     "within_1pp": _mean(x <= 1.0 for x in d)})
    healthy = [a for a in accel if a.case.group is None]
    return {"rows": rows, "same_location": _mean(a.location == c.location and a.state == c.state for c, a in pairs),
            "healthy_alerts": sum(a.alerts for a in healthy), "healthy_screens": len(healthy),
            "commissioned": sum(a.commissioned for a in healthy)}


def format_compare(result: dict[str, Any], err: float) -> str:
    lines = [f"accelerometer path (four corners, sensitivities within ±{100 * err:g} % per axis, commissioned) "
             "beside the centroid path, same cases:",
             f"  same verdict: {result['same_location']:.1%}; healthy screens: {result['healthy_alerts']} spring "
             f"alerts on {result['healthy_screens']} ({result['commissioned']} commissioned)",
             f"  {'health':>7} {'cases':>5}  {'mean diff':>9} {'worst':>7} {'within 1 pp':>11}"]
    lines += [f"  {r['health']:7.2f} {r['cases']:5d}  {r['diff_mean_pp']:7.2f}pp {r['diff_max_pp']:5.2f}pp "
              f"{r['within_1pp']:11.1%}" for r in result["rows"]]
    return "\n".join(lines)
