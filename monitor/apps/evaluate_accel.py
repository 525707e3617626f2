"""``python -m monitor evaluate --accel [LAYOUT]``: the accelerometer path beside the centroid path, and sensor faults.

Every case of the evaluation grid (:func:`~monitor.apps.evaluate.grid`) runs
twice through a fresh pipeline: as CentroidBlocks, and as the AccelBlocks of a
sensor layout (by default four corner sensors at (±2.2, 0.2, ±1.5) m) whose
sensitivities are drawn within the layout's ``sensitivity_error`` per axis (a
new draw per case). The figures compare the two end-of-run summaries. Then each
kind of sensor fault is injected into one sensor (the faults taken in turn over
the layout's sensors, in its order) of a healthy screen and of a screen whose
group B is at 65 % ``ONSET_S`` into a 60 s run: it must be named in a
``sensor_fault`` alert, with no ``spring_fault`` on the healthy screen, and the
B screen's health is set beside the centroid path's on the same screen. Last,
the two sensors nearest the feed end go dead: on four corners that leaves the
other two on one line, and the screen's last hops must be ``unknown`` (the summary keeps the verdict of
the hops it could judge).

>>> [f"{f}@{s[0]}" for f, s, g in sensor_faults(default_layout())[:5:2]]
['dead@feed-left', 'flip:x@feed-right', 'flip:y@discharge-left']
>>> sensor_faults(default_layout())[-1]
('dead', ('feed-left', 'feed-right'), None)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..constants import AlertKind, State
from ..physics.accelerometers import Layout, default_layout
from ..physics.scenario import DEFAULT_NOISE_UM, Scenario
from ..physics.simulator import simulate
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..records import Alert
from .argtypes import cores
from .evaluate import Case, Outcome, grid, run_case
from .evaluate_asbuilt import error_pp, located

__all__ = ["evaluate_accel", "SENSOR_FAULTS", "sensor_faults", "run_sensor_fault", "centroid_case", "format_accel",
           "compare_as_built", "format_compare", "without_faults", "CALIBRATED"]

ONSET_S = 15.0
CALIBRATED = 0.003  # the corners' sensitivity error unless told: calibrated sensors
B_HEALTH = 0.65  # the spring fault of the screens with one
SENSOR_FAULTS = ("dead", "flip:x", "flip:y", "swap:xy", "gain:0.7", "loose", "drift:0.3", "missing")


def without_faults(layout: Layout) -> Layout:
    """The layout with no sensor fault of its own (the evaluation injects its own)."""
    return replace(layout, sensors=tuple(replace(s, fault="", fault_onset_s=0.0) for s in layout.sensors))


def sensor_faults(layout: Layout) -> list[tuple[str, tuple[str, ...], str | None]]:
    """(fault, the sensors it is put on, the screen's spring fault) of each sensor-fault run on ``layout``:
    each fault of ``SENSOR_FAULTS`` on the next sensor in the layout's order, on a healthy and a B screen; then
    the two sensors nearest the feed end (largest x) both dead."""
    names = [s.name for s in layout.sensors]
    runs: list[tuple[str, tuple[str, ...], str | None]] = [
        (f, (names[i % len(names)],), g) for i, f in enumerate(SENSOR_FAULTS) for g in (None, "B")]
    feed = sorted(layout.sensors, key=lambda s: -s.position[0])[:2]
    if len(feed) == 2:
        runs.append(("dead", tuple(s.name for s in sorted(feed, key=lambda s: names.index(s.name))), None))
    return runs


def _pair(case: Case, duration_s: float, cfg: MonitorConfig, layout: Layout) -> tuple[Outcome, Outcome]:
    return run_case(case, duration_s, cfg), run_case(case, duration_s, cfg, layout)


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
    reason: str  # the last hop's, when it is unknown
    health: float | None = None  # end-of-run summary's
    centroid_health: float | None = None  # the same screen on the centroid path (a screen with a spring fault)


def run_sensor_fault(fault: str, sensors: tuple[str, ...], group: str | None, layout: Layout | None = None,
                     config: MonitorConfig | None = None, duration_s: float = 60.0, seed: int = 0) -> SensorFaultRun:
    """One screen whose sensors ``sensors`` of ``layout`` (default: the four corners, calibrated) get ``fault``
    at ``ONSET_S``."""
    base = layout or default_layout(sensitivity_error=CALIBRATED)
    faulty = replace(base, sensors=tuple(replace(s, fault=fault, fault_onset_s=ONSET_S) if s.name in sensors else s
                                         for s in base.sensors))
    sc = Scenario(screen_id="ev", duration_s=duration_s, fault_group=group, fault_health=B_HEALTH if group else 1.0,
                  seed=seed, accel=faulty)
    p = Pipeline(config)
    alerts = [o for b in simulate(p.model, sc) for o in p.update(b) if isinstance(o, Alert) and o.active]
    named = [a for a in alerts if a.kind == AlertKind.SENSOR_FAULT and a.location in sensors]
    wrong = {a.location for a in alerts if a.kind == AlertKind.SENSOR_FAULT and a.location not in sensors}
    s, latest = p.summary("ev"), p.snapshot("ev").latest
    return SensorFaultRun(fault, "+".join(sensors), group, named[0].time - sc.t0 - ONSET_S if named else None,
                          len(wrong), sum(a.kind == AlertKind.SPRING_FAULT for a in alerts), s["state"],
                          s["location"], latest.reason if latest is not None and latest.state == State.UNKNOWN else "",
                          s["health"])


def centroid_case(group: str, seed: int = 0) -> Case:
    """The screen of :func:`run_sensor_fault` with a spring fault, as a grid case: what the centroid path reads
    of it (:func:`~monitor.apps.evaluate.run_case`) is the same for every sensor fault, so it runs once."""
    return Case(group, B_HEALTH, 1.0, 1.0, 1.0, DEFAULT_NOISE_UM, seed)


def _mean(v: Iterable[float]) -> float:
    x = list(v)
    return float(np.mean(x)) if x else math.nan


def evaluate_accel(quick: bool = False, layout: Layout | None = None, duration_s: float = 24.0, jobs: int = 0,
                   config: MonitorConfig | None = None, progress: Callable[[int, int], None] | None = None,
                   name: str = "four corner accelerometers") -> dict[str, Any]:
    """The grid on both paths and the sensor faults, seen through ``layout`` (default: the four corners,
    calibrated to ±0.3 %; its own sensor faults left out) in ``jobs`` processes; scored. ``name`` says
    what the layout is, in the report."""
    cases, cfg = grid(quick), config or MonitorConfig()
    lay = without_faults(layout or default_layout(sensitivity_error=CALIBRATED))
    with ProcessPoolExecutor(jobs or cores()) as ex:
        futures: list[Future[Any]] = [ex.submit(_pair, c, duration_s, cfg, lay) for c in cases]
        futures += [ex.submit(run_sensor_fault, f, s, g, lay, cfg) for f, s, g in sensor_faults(lay)]
        futures.append(ex.submit(run_case, centroid_case("B"), 60.0, cfg))  # run_sensor_fault's duration
        done: list[Any] = []
        for i, fut in enumerate(futures):
            done.append(fut.result())
            if progress is not None:
                progress(i + 1, len(futures))
    pairs, runs, ref = done[: len(cases)], done[len(cases):-1], done[-1]
    runs = [replace(r, centroid_health=ref.health) if r.group == "B" else r for r in runs]
    return {"grid": {"cases": len(cases), "sensitivity_error": lay.sensitivity_error, "quick": quick,
                     "layout": name, "sensors": len(lay.sensors)},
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
    lines = [f"{g['cases']} grid cases on both paths; {g['layout']}, sensitivities within "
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
        if r["centroid_health"] is not None and r["state"] == "faulty" and r["health"] is not None:
            verdict += f" {r['health']:.1%} (centroid path {r['centroid_health']:.1%})"
        lines.append(f"  {r['fault']:>9} on {r['sensor']:<26} {screen:<16} {named:<18} other sensors named "
                     f"{r['wrong_sensors']}, spring alerts {r['spring_alerts']}, ends {verdict}"
                     + (f"; last hop unknown ({r['reason']})" if r["reason"] else ""))
    return "\n".join(lines)


def compare_as_built(centroid: list[Any], accel: list[Any]) -> dict[str, Any]:
    """The same commissioned as-built cases on both paths (:func:`~monitor.apps.evaluate_asbuilt.run_screen`):
    how far apart the paths read, and how far each reads from the truth (the case's health)."""
    pairs = [(c, a) for c, a in zip(centroid, accel) if c.case.group is not None]
    rows = []
    for h in sorted({c.case.health for c, _ in pairs}):
        sel = [(c, a) for c, a in pairs if c.case.health == h]
        d = [100 * abs((a.health or 1.0) - (c.health or 1.0)) for c, a in sel]
        rows.append({"health": h, "cases": len(d), "diff_mean_pp": _mean(d), "diff_max_pp": max(d),
                     "within_1pp": _mean(x <= 1.0 for x in d),
                     "accel_mae_pp": _mean(error_pp(a) for _, a in sel),
                     "centroid_mae_pp": _mean(error_pp(c) for c, _ in sel)})
    healthy = [a for a in accel if a.case.group is None]
    return {"rows": rows, "same_location": _mean(a.location == c.location and a.state == c.state for c, a in pairs),
            "accel_location": _mean(located(a) for _, a in pairs),
            "centroid_location": _mean(located(c) for c, _ in pairs),
            "healthy_alerts": sum(a.alerts for a in healthy), "healthy_screens": len(healthy),
            "commissioned": sum(a.commissioned for a in healthy)}


def format_compare(result: dict[str, Any], err: float, name: str = "four corner accelerometers") -> str:
    lines = [f"accelerometer path ({name}, sensitivities within ±{100 * err:g} % per axis, commissioned) "
             "beside the centroid path, same cases:",
             f"  same verdict: {result['same_location']:.1%}; location right: accel {result['accel_location']:.1%}, "
             f"centroid {result['centroid_location']:.1%}; healthy screens: {result['healthy_alerts']} spring "
             f"alerts on {result['healthy_screens']} ({result['commissioned']} commissioned)",
             f"  {'':13}  {'accel vs centroid path':^31}  {'health MAE to the truth':^23}",
             f"  {'health':>7} {'cases':>5}  {'mean diff':>9} {'worst':>7} {'within 1 pp':>11}  "
             f"{'accel':>11} {'centroid':>11}"]
    lines += [f"  {r['health']:7.2f} {r['cases']:5d}  {r['diff_mean_pp']:7.2f}pp {r['diff_max_pp']:5.2f}pp "
              f"{r['within_1pp']:11.1%}  {r['accel_mae_pp']:9.2f}pp {r['centroid_mae_pp']:9.2f}pp"
              for r in result["rows"]]
    return "\n".join(lines)
