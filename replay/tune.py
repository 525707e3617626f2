"""``python -m replay tune``: sweep the alert settings on labelled recordings.

The pipeline runs once per recording; its per-hop decisions (state, location,
health at each sample time) do not depend on the alert settings, so every
setting only re-runs the cheap alert state machine
(:class:`~monitor.diagnosis.alerts.SpringFaultTracker`) over those decisions. Each
setting is scored against the recordings' ``scenario`` metadata:

- per faulty screen, the highest level its fault reaches (an alert after the
  onset at the right group) and the detection delay (first such alert minus
  the onset; for a growing fault, minus the start of the growth);
- false alerts per hour of healthy data (healthy screens and the time before
  an onset): alerts raised on healthy screens, before the onset, or at the wrong group.

A setting under which any fault reaches a lower level than under the current
settings is never chosen (the current settings always qualify). Of the others,
the best detects the most, then raises the fewest false alerts per healthy
hour, then is the quickest, then takes faults higher; remaining ties go to the
setting closest to the current one. Without a faulty recording or without
healthy data there is nothing to weigh, and :class:`CannotTune` is raised.
The critical threshold stays as it is (the 20 % replacement limit by default).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from monitor.diagnosis.alerts import MAX_CLEAR_HEALTH, AlertSettings, SpringFaultTracker
from monitor.errors import ConfigError, RecordingError
from monitor.io.replay import replay
from monitor.pipeline.config import MonitorConfig
from monitor.records import Alert

from .tune_score import SWEPT, CannotTune, Truth, admissible, best, choice_key, score, truth_of

__all__ = ["Truth", "Screen", "Tuning", "CannotTune", "truth_of", "load", "alerts_for", "score", "sweep", "best",
           "tune", "plot_tradeoff", "format_tuning", "json_safe"]

WARNING = (0.8, 0.85, 0.9, 0.95)
ALARM = (0.6, 0.7, 0.75)
ON_DELAY = (0.0, 2.0, 4.0, 6.0, 10.0)
HYSTERESIS = (0.01, 0.03, 0.05)


@dataclass
class Screen:
    truth: Truth
    decisions: list[tuple[float, str, str | None, float | None, dict[str, float]]]  # (time, state, location,
    # health, every group's fitted health): what the pipeline's alert tracker is given per hop


def load(recordings: Sequence[Path], config: MonitorConfig,
         progress: Callable[[int, int, str], None] | None = None) -> tuple[list[Screen], list[str]]:
    """Run each recording through the pipeline once; returns the labelled screens and notes (one that is not MCAP
    left out; :class:`RecordingError` when none is).
    ``progress(bytes read, bytes of all the recordings, file name)`` as replay calls it."""
    screens, notes, unread = [], [], []
    sizes = [Path(p).stat().st_size for p in recordings]
    for i, path in enumerate(recordings):
        before = sum(sizes[:i])
        shown = None if progress is None else (  # one recording's bytes as a share of all of them
            lambda done, _, name, before=before: progress(before + done, sum(sizes), name))
        try:
            result = replay([path], config, progress=shown)
        except RecordingError as exc:  # not MCAP: the other recordings are tuned on
            unread.append(exc)
            notes.append(f"{exc}; left out")
            continue
        notes += result.file_warnings()  # cut short, damaged chunks
        metas = {m["screen_id"]: m for f in result.files for m in f.scenarios if "screen_id" in m}
        for sid in result.screen_ids:
            if sid not in metas:
                notes.append(f"{path}: screen {sid} has no scenario metadata; left out")
                continue
            st = result.snapshot(sid)
            feats = [f for f in result.features if f.screen_id == sid]
            screens.append(Screen(truth_of(metas[sid], st.t_first or 0.0, st.t_last or 0.0),
                                  [(f.time, f.state, f.location, f.health, f.group_health) for f in feats]))
    if recordings and len(unread) == len(recordings):  # not one is MCAP: as replay, one line
        raise unread[0]
    return screens, notes


def alerts_for(screen: Screen, settings: AlertSettings) -> list[Alert]:
    tracker = SpringFaultTracker(screen.truth.screen_id, settings)
    out = []
    for t, state, loc, health, fitted in screen.decisions:  # as the pipeline: the same hold on healthy hops
        out += tracker.update(t, state, loc, health, tracker.fitted(fitted))
    return out


def _row(screens: list[Screen], s: AlertSettings) -> dict[str, Any]:
    return {k: getattr(s, k) for k in SWEPT} | score([(sc.truth, alerts_for(sc, s)) for sc in screens])


def sweep(screens: list[Screen], base: AlertSettings) -> list[dict[str, Any]]:
    """Every setting of the grid valid with ``base``'s critical threshold, scored."""
    rows = []
    for w, a, d, h in itertools.product(WARNING, ALARM, ON_DELAY, HYSTERESIS):
        if not base.critical < a < w or w + h > MAX_CLEAR_HEALTH:  # the latter: never cleared after a repair
            continue
        rows.append(_row(screens, replace(base, warning=w, alarm=a, on_delay_s=d, hysteresis=h)))
    return rows


def plot_tradeoff(rows: list[dict[str, Any]], chosen: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    sc = ax.scatter([r["false_per_healthy_hour"] for r in rows], [r["mean_delay_s"] for r in rows],
                    c=[100 * r["detection_rate"] for r in rows], cmap="viridis", s=18)
    ax.scatter([chosen["false_per_healthy_hour"]], [chosen["mean_delay_s"]], s=160, facecolors="none",
               edgecolors="red", label="chosen")
    fig.colorbar(sc, label="detection rate (%)")
    ax.set(xlabel="false alerts per hour of healthy data", ylabel="mean detection delay (s)",
           title=f"alert settings on {chosen['faulty_screens']} faulty screens, "
                 f"{chosen['screen_hours'] * 60:.0f} screen-minutes")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _levels(r: dict[str, Any]) -> str:
    return " ".join((lv or "-")[0].upper() for lv in r["levels"])


def format_row(r: dict[str, Any]) -> str:
    delay = f"{r['mean_delay_s']:9.1f}" if math.isfinite(r["mean_delay_s"]) else f"{'-':>9}"
    return (f"{r['warning']:7.2f} {r['alarm']:6.2f} {r['on_delay_s']:8.1f} {r['hysteresis']:6.2f} | "
            f"{r['detection_rate']:8.1%} {r['false_per_healthy_hour']:10.2f} {delay}  {_levels(r)}")


@dataclass
class Tuning:
    screens: list[Screen]
    rows: list[dict[str, Any]]  # every setting's scores
    chosen: dict[str, Any]  # the best row
    config: MonitorConfig  # the starting settings with the chosen alert settings
    current: dict[str, Any]  # the current settings' row (never worse on levels than the chosen)


def tune(screens: list[Screen], config: MonitorConfig) -> Tuning:
    """Sweep the alert settings on labelled screens and choose the best that lowers no fault's level."""
    if not screens:
        raise CannotTune("no recording with scenario metadata to tune on")
    if not any(s.truth.fault_group for s in screens):
        raise CannotTune("no faulty recording (scenario with a fault): detection cannot be measured, "
                         "so no setting can be chosen")
    if not sum(s.truth.healthy for s in screens) > 0:
        raise CannotTune("no healthy data (a healthy screen, or time before an onset): false alerts cannot "
                         "be measured, so no setting can be chosen")
    current = _row(screens, config.alerts)
    rows = sweep(screens, config.alerts)
    chosen = best(rows, current)
    chosen = next((r for r in rows if all(r[k] == chosen[k] for k in SWEPT)), chosen)
    tuned = replace(config, alerts=replace(config.alerts, **{k: chosen[k] for k in SWEPT}))
    text = tuned.to_toml()
    try:
        if MonitorConfig.from_toml(text) != tuned:
            raise ConfigError("the settings do not survive a TOML round trip")
    except ConfigError as exc:
        raise CannotTune(f"refusing to write the tuned settings: {exc}") from None
    return Tuning(screens, rows, chosen, tuned, current)


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinity replaced by None (JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def format_tuning(t: Tuning, current: AlertSettings, seconds: float, top: int) -> str:
    """The trade-off table (``top`` admissible rows, best first), the current settings' row and the choice."""
    screens, rows, chosen, now = t.screens, t.rows, t.chosen, t.current
    faulty_ids = [s.truth.screen_id for s in screens if s.truth.fault_group is not None]
    faulty = len(faulty_ids)
    ok = [r for r in rows if admissible(r, now)]
    lines = [f"{len(screens)} labelled screens ({faulty} faulty, {len(screens) - faulty} healthy), "
             f"{sum(s.truth.hours for s in screens) * 60:.1f} screen-minutes "
             f"({now['healthy_hours'] * 60:.1f} of healthy data); {len(rows)} settings, {len(ok)} lower no "
             f"fault's level ({seconds:.1f} s)\n",
             f"{'warning':>7} {'alarm':>6} {'on-delay':>8} {'hyst':>6} | {'detected':>8} {'false/h':>10} "
             f"{'delay s':>9}  level per faulty screen (W/A/C, - none)"]
    ranked = sorted(ok, key=lambda r: choice_key(r, now))
    lines += [format_row(r) + ("   <- chosen" if r is chosen else "") for r in ranked[:top]]
    if any(now[k] != chosen[k] for k in SWEPT):
        lines.append(format_row(now) + "   <- current settings")
    delay = f"{chosen['mean_delay_s']:.1f} s" if math.isfinite(chosen["mean_delay_s"]) else "-"
    lines += [f"\nchosen: warning {chosen['warning']}, alarm {chosen['alarm']}, on-delay {chosen['on_delay_s']} s, "
              f"hysteresis {chosen['hysteresis']}: detects {chosen['detected']}/{chosen['faulty_screens']}, "
              f"{chosen['false_alerts']} false alerts, mean delay {delay}",
              "levels reached (chosen / current): " + ", ".join(
                  f"{sid} {a or 'none'}/{b or 'none'}" for sid, a, b in zip(faulty_ids, chosen["levels"], now["levels"]))]
    return "\n".join(lines)
