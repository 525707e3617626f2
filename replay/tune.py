"""``python -m replay tune``: sweep the alert settings on labelled recordings.

The pipeline runs once per recording; its per-hop decisions (state, location,
health at each sample time) do not depend on the alert settings, so every
setting only re-runs the cheap alert state machine
(:class:`~monitor.diagnosis.alerts.SpringFaultTracker`) over those decisions. Each
setting is scored against the recordings' ``scenario`` metadata:

- detection rate: faulty screens with a ``spring_fault`` alert raised after the
  fault's onset at the right group;
- false alerts per screen-hour: alerts raised on healthy screens, before the
  onset, or at the wrong group;
- mean detection delay: alert time minus onset (for a growing fault, minus the
  start of the growth, so it includes the time to reach the threshold).

The best setting detects the most, then raises the fewest false alerts, then is
the quickest. The critical threshold stays at the 20 % replacement limit.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from monitor.diagnosis.alerts import AlertSettings, SpringFaultTracker
from monitor.errors import MonitorError
from monitor.io.replay import replay
from monitor.pipeline.config import MonitorConfig
from monitor.records import Alert

__all__ = ["Truth", "Screen", "Tuning", "truth_of", "load", "alerts_for", "score", "sweep", "best", "tune",
           "plot_tradeoff", "format_tuning", "recording_paths"]

WARNING = (0.8, 0.85, 0.9, 0.95)
ALARM = (0.6, 0.7, 0.75)
ON_DELAY = (0.0, 2.0, 4.0, 6.0, 10.0)
HYSTERESIS = (0.01, 0.03, 0.05)


@dataclass
class Truth:
    screen_id: str
    fault_group: str | None
    onset: float | None  # UNIX time the fault starts
    hours: float  # screen-hours of data


@dataclass
class Screen:
    truth: Truth
    decisions: list[tuple[float, str, str | None, float | None]]  # (time, state, location, health)


def truth_of(meta: dict[str, str], t_first: float, t_last: float) -> Truth:
    group = meta.get("fault_group") or None
    if group is not None and float(meta.get("health", "1") or 1) >= 1.0:
        group = None
    onset = float(meta.get("t0", t_first)) + float(meta.get("onset_s", 0) or 0) if group else None
    return Truth(meta["screen_id"], group, onset, (t_last - t_first) / 3600)


def load(recordings: Sequence[Path], config: MonitorConfig) -> tuple[list[Screen], list[str]]:
    """Run each recording through the pipeline once; returns the labelled screens and notes."""
    screens, notes = [], []
    for path in recordings:
        result = replay([path], config)
        metas = {m["screen_id"]: m for f in result.files for m in f.scenarios if "screen_id" in m}
        for sid in result.screen_ids:
            if sid not in metas:
                notes.append(f"{path}: screen {sid} has no scenario metadata; left out")
                continue
            st = result.snapshot(sid)
            feats = [f for f in result.features if f.screen_id == sid]
            screens.append(Screen(truth_of(metas[sid], st.t_first or 0.0, st.t_last or 0.0),
                                  [(f.time, f.state, f.location, f.health) for f in feats]))
    return screens, notes


def alerts_for(screen: Screen, settings: AlertSettings) -> list[Alert]:
    tracker = SpringFaultTracker(screen.truth.screen_id, settings)
    out = []
    for t, state, loc, health in screen.decisions:
        out += tracker.update(t, state, loc, health)
    return out


def score(pairs: list[tuple[Truth, list[Alert]]]) -> dict[str, Any]:
    """Detection rate, false alerts per screen-hour and mean delay from alerts against the truth."""
    faulty = detected = false = 0
    delays = []
    hours = sum(t.hours for t, _ in pairs)
    for truth, alerts in pairs:
        raised, active = [], False
        for a in (a for a in alerts if a.kind == "spring_fault"):
            if a.active and not active:
                raised.append(a)
            active = a.active
        onset = truth.onset
        good = [a for a in raised if truth.fault_group and onset is not None and a.time >= onset
                and a.location == truth.fault_group]
        false += len(raised) - len(good[:1]) if good else len(raised)
        if truth.fault_group:
            faulty += 1
            if good:
                detected += 1
                delays.append(good[0].time - (onset or 0.0))
    return {"detection_rate": detected / faulty if faulty else math.nan,
            "false_per_screen_hour": false / hours if hours else math.nan,
            "mean_delay_s": sum(delays) / len(delays) if delays else math.nan,
            "detected": detected, "faulty_screens": faulty, "false_alerts": false,
            "screen_hours": hours}


def sweep(screens: list[Screen], base: AlertSettings) -> list[dict[str, Any]]:
    rows = []
    for w, a, d, h in itertools.product(WARNING, ALARM, ON_DELAY, HYSTERESIS):
        if a >= w:
            continue
        s = replace(base, warning=w, alarm=a, on_delay_s=d, hysteresis=h)
        rows.append({"warning": w, "alarm": a, "on_delay_s": d, "hysteresis": h,
                     **score([(sc.truth, alerts_for(sc, s)) for sc in screens])})
    return rows


def best(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def key(r: dict[str, Any]) -> tuple[float, ...]:
        delay = r["mean_delay_s"] if not math.isnan(r["mean_delay_s"]) else math.inf
        return (-r["detection_rate"], r["false_per_screen_hour"], delay, -r["on_delay_s"], -r["hysteresis"])
    return min(rows, key=key)


def plot_tradeoff(rows: list[dict[str, Any]], chosen: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    sc = ax.scatter([r["false_per_screen_hour"] for r in rows], [r["mean_delay_s"] for r in rows],
                    c=[100 * r["detection_rate"] for r in rows], cmap="viridis", s=18)
    ax.scatter([chosen["false_per_screen_hour"]], [chosen["mean_delay_s"]], s=160, facecolors="none",
               edgecolors="red", label="chosen")
    fig.colorbar(sc, label="detection rate (%)")
    ax.set(xlabel="false alerts per screen-hour", ylabel="mean detection delay (s)",
           title=f"alert settings on {chosen['faulty_screens']} faulty screens, "
                 f"{chosen['screen_hours'] * 60:.0f} screen-minutes")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_row(r: dict[str, Any]) -> str:
    return (f"{r['warning']:7.2f} {r['alarm']:6.2f} {r['on_delay_s']:8.1f} {r['hysteresis']:6.2f} | "
            f"{r['detection_rate']:8.1%} {r['false_per_screen_hour']:10.2f} {r['mean_delay_s']:9.1f}")


def recording_paths(args: Sequence[str]) -> list[Path]:
    """MCAP files, folders expanded to the ``*.mcap`` in them."""
    return [p for arg in args for p in (sorted(Path(arg).glob("*.mcap")) if Path(arg).is_dir() else [Path(arg)])]


@dataclass
class Tuning:
    screens: list[Screen]
    rows: list[dict[str, Any]]  # every setting's scores
    chosen: dict[str, Any]  # the best row
    config: MonitorConfig  # the starting settings with the chosen alert settings


def tune(screens: list[Screen], config: MonitorConfig) -> Tuning:
    """Sweep the alert settings on labelled screens and choose the best."""
    if not screens:
        raise MonitorError("no recording with scenario metadata to tune on")
    rows = sweep(screens, config.alerts)
    chosen = best(rows)
    tuned = replace(config, alerts=replace(config.alerts, warning=chosen["warning"], alarm=chosen["alarm"],
                                           on_delay_s=chosen["on_delay_s"], hysteresis=chosen["hysteresis"]))
    return Tuning(screens, rows, chosen, tuned)


def format_tuning(t: Tuning, current: AlertSettings, seconds: float, top: int) -> str:
    """The trade-off table (``top`` rows), the current settings' row and the choice."""
    screens, rows, chosen = t.screens, t.rows, t.chosen
    faulty = sum(s.truth.fault_group is not None for s in screens)
    lines = [f"{len(screens)} labelled screens ({faulty} faulty, {len(screens) - faulty} healthy), "
             f"{sum(s.truth.hours for s in screens) * 60:.1f} screen-minutes; {len(rows)} settings "
             f"({seconds:.1f} s)\n",
             f"{'warning':>7} {'alarm':>6} {'on-delay':>8} {'hyst':>6} | {'detected':>8} {'false/h':>10} {'delay s':>9}"]
    ranked = sorted(rows, key=lambda r: (-r["detection_rate"], r["false_per_screen_hour"],
                                         r["mean_delay_s"] if not math.isnan(r["mean_delay_s"]) else math.inf))
    lines += [format_row(r) + ("   <- chosen" if r is chosen else "") for r in ranked[:top]]
    now = next((r for r in rows if (r["warning"], r["alarm"], r["on_delay_s"], r["hysteresis"]) ==
                (current.warning, current.alarm, current.on_delay_s, current.hysteresis)), None)
    if now is not None and now is not chosen:
        lines.append(format_row(now) + "   <- current settings")
    lines.append(f"\nchosen: warning {chosen['warning']}, alarm {chosen['alarm']}, on-delay {chosen['on_delay_s']} s, "
                 f"hysteresis {chosen['hysteresis']}: detects {chosen['detected']}/{chosen['faulty_screens']}, "
                 f"{chosen['false_alerts']} false alerts, mean delay {chosen['mean_delay_s']:.1f} s")
    return "\n".join(lines)
