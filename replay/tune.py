"""``python -m replay tune``: sweep the alert settings on labelled recordings.

The pipeline runs once per recording; its per-hop decisions (state, location,
health at each sample time) do not depend on the alert settings, so every
setting only re-runs the cheap alert state machine
(:class:`~monitor.alerts.SpringFaultTracker`) over those decisions. Each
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
import json
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from monitor.alerts import AlertSettings, SpringFaultTracker
from monitor.config import MonitorConfig
from monitor.contract import Alert

from .replay import replay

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


def truth_of(meta: dict, t_first: float, t_last: float) -> Truth:
    group = meta.get("fault_group") or None
    if group is not None and float(meta.get("health", "1") or 1) >= 1.0:
        group = None
    onset = float(meta.get("t0", t_first)) + float(meta.get("onset_s", 0) or 0) if group else None
    return Truth(meta["screen_id"], group, onset, (t_last - t_first) / 3600)


def load(recordings: list, config: MonitorConfig) -> tuple[list[Screen], list[str]]:
    """Run each recording through the pipeline once; returns the labelled screens and notes."""
    screens, notes = [], []
    for path in recordings:
        result = replay([path], config)
        metas = {m["screen_id"]: m for f in result.files for m in f.scenarios if "screen_id" in m}
        for sid, st in sorted(result.pipeline.screens.items()):
            if sid not in metas:
                notes.append(f"{path}: screen {sid} has no scenario metadata; left out")
                continue
            feats = [f for f in result.features if f.screen_id == sid]
            screens.append(Screen(truth_of(metas[sid], st.t_first, st.t_last),
                                  [(f.time, f.state, f.location, f.health) for f in feats]))
    return screens, notes


def alerts_for(screen: Screen, settings: AlertSettings) -> list[Alert]:
    tracker = SpringFaultTracker(screen.truth.screen_id, settings)
    out = []
    for t, state, loc, health in screen.decisions:
        out += tracker.update(t, state, loc, health)
    return out


def score(pairs: list[tuple[Truth, list[Alert]]]) -> dict:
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
        good = [a for a in raised if truth.fault_group and a.time >= truth.onset and a.location == truth.fault_group]
        false += len(raised) - len(good[:1]) if good else len(raised)
        if truth.fault_group:
            faulty += 1
            if good:
                detected += 1
                delays.append(good[0].time - truth.onset)
    return {"detection_rate": detected / faulty if faulty else math.nan,
            "false_per_screen_hour": false / hours if hours else math.nan,
            "mean_delay_s": sum(delays) / len(delays) if delays else math.nan,
            "detected": detected, "faulty_screens": faulty, "false_alerts": false,
            "screen_hours": hours}


def sweep(screens: list[Screen], base: AlertSettings) -> list[dict]:
    rows = []
    for w, a, d, h in itertools.product(WARNING, ALARM, ON_DELAY, HYSTERESIS):
        if a >= w:
            continue
        s = replace(base, warning=w, alarm=a, on_delay_s=d, hysteresis=h)
        rows.append({"warning": w, "alarm": a, "on_delay_s": d, "hysteresis": h,
                     **score([(sc.truth, alerts_for(sc, s)) for sc in screens])})
    return rows


def best(rows: list[dict]) -> dict:
    def key(r):
        delay = r["mean_delay_s"] if not math.isnan(r["mean_delay_s"]) else math.inf
        return (-r["detection_rate"], r["false_per_screen_hour"], delay, -r["on_delay_s"], -r["hysteresis"])
    return min(rows, key=key)


def plot_tradeoff(rows: list[dict], chosen: dict, path: Path) -> None:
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


def format_row(r: dict) -> str:
    return (f"{r['warning']:7.2f} {r['alarm']:6.2f} {r['on_delay_s']:8.1f} {r['hysteresis']:6.2f} | "
            f"{r['detection_rate']:8.1%} {r['false_per_screen_hour']:10.2f} {r['mean_delay_s']:9.1f}")


def run(args) -> int:
    started = time.monotonic()
    cfg = MonitorConfig.load(args.config)
    paths = [p for arg in args.recordings for p in (sorted(Path(arg).glob("*.mcap")) if Path(arg).is_dir()
                                                    else [Path(arg)])]
    screens, notes = load(paths, cfg)
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    if not screens:
        print("error: no recording with scenario metadata to tune on", file=sys.stderr)
        return 2
    rows = sweep(screens, cfg.alerts)
    chosen = best(rows)
    tuned = replace(cfg, alerts=replace(cfg.alerts, warning=chosen["warning"], alarm=chosen["alarm"],
                                        on_delay_s=chosen["on_delay_s"], hysteresis=chosen["hysteresis"]))
    Path(args.out).write_text(tuned.to_toml())
    plot_tradeoff(rows, chosen, Path(args.png))
    if args.json:
        print(json.dumps({"chosen": chosen, "rows": rows, "screens": len(screens)}, indent=2))
        return 0
    faulty = sum(s.truth.fault_group is not None for s in screens)
    print(f"{len(screens)} labelled screens ({faulty} faulty, {len(screens) - faulty} healthy), "
          f"{sum(s.truth.hours for s in screens) * 60:.1f} screen-minutes; {len(rows)} settings "
          f"({time.monotonic() - started:.1f} s)\n")
    header = f"{'warning':>7} {'alarm':>6} {'on-delay':>8} {'hyst':>6} | {'detected':>8} {'false/h':>10} {'delay s':>9}"
    print(header)
    ranked = sorted(rows, key=lambda r: (-r["detection_rate"], r["false_per_screen_hour"],
                                         r["mean_delay_s"] if not math.isnan(r["mean_delay_s"]) else math.inf))
    for r in ranked[: args.top]:
        print(format_row(r) + ("   <- chosen" if r is chosen else ""))
    current = next((r for r in rows if (r["warning"], r["alarm"], r["on_delay_s"], r["hysteresis"]) ==
                    (cfg.alerts.warning, cfg.alerts.alarm, cfg.alerts.on_delay_s, cfg.alerts.hysteresis)), None)
    if current is not None and current is not chosen:
        print(format_row(current) + "   <- current settings")
    print(f"\nchosen: warning {chosen['warning']}, alarm {chosen['alarm']}, on-delay {chosen['on_delay_s']} s, "
          f"hysteresis {chosen['hysteresis']}: detects {chosen['detected']}/{chosen['faulty_screens']}, "
          f"{chosen['false_alerts']} false alerts, mean delay {chosen['mean_delay_s']:.1f} s")
    print(f"wrote {args.out} (use: --config {args.out}) and {args.png}")
    return 0
