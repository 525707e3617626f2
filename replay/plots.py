"""PNG plots of a replay, per screen: health over time, the six signals (a few cycles, at the first alert
or, with none, at the end), and the ellipses. :func:`figures` builds them, :func:`write_plots` saves them."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from monitor.dsp.kalman import Resonator  # noqa: E402
from monitor.io.replay import ReplayResult  # noqa: E402
from monitor.pipeline.config import MonitorConfig  # noqa: E402
from monitor.records import Alert, CentroidBlock, Features, Output  # noqa: E402

from .plot_signals import SPAN_S, WARMUP_S, ellipse_figure, signals_figure  # noqa: E402

__all__ = ["SignalCapture", "figures", "write_plots", "health_title"]


class SignalCapture:
    """Keeps each screen's last ``keep_s`` seconds of blocks, and a copy of them at its first spring-fault alert."""

    def __init__(self, keep_s: float = SPAN_S + WARMUP_S + 0.2):
        self.keep_s = keep_s
        self.recent: dict[str, deque[CentroidBlock]] = {}
        self.captured: dict[str, tuple[Alert, list[CentroidBlock]]] = {}  # id -> (first alert, blocks up to it)

    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        q = self.recent.setdefault(block.screen_id, deque())
        q.append(block)
        while q and q[0].t_end < block.t_end - self.keep_s:
            q.popleft()

    def on_outputs(self, outputs: list[Output]) -> None:
        for o in outputs:
            if isinstance(o, Alert) and o.kind == "spring_fault" and o.active and o.screen_id not in self.captured:
                self.captured[o.screen_id] = (o, list(self.recent.get(o.screen_id, [])))


def health_title(sid: str, summary: dict[str, Any]) -> str:
    """What the health plot shows, from the screen's summary (its verdict at the end).

    >>> health_title("s1", {"state": "healthy", "health": 1.0})
    's1: healthy at the end, no faulty group (model-based health 100%)'
    >>> health_title("b", {"state": "faulty", "location": "B", "side": "feed", "health": 0.6})
    'b: spring group B (feed end) faulty at the end, health 60%'
    """
    if summary["state"] == "faulty":
        return f"{sid}: spring group {summary['location']} ({summary['side']} end) faulty at the end, " \
               f"health {summary['health']:.0%}"
    if summary["state"] == "healthy":
        return f"{sid}: healthy at the end, no faulty group (model-based health {summary['health']:.0%})"
    return f"{sid}: not judged at the end (no steady running to judge)"


def _health_figure(sid: str, feats: list[Features], alerts: list[Alert], t_first: float, cfg: MonitorConfig,
                   title: str) -> Figure:
    t = np.array([f.time - t_first for f in feats])
    h, sig, hp = (np.array([np.nan if v is None else v for v in vals]) for vals in
                  zip(*((f.health, f.health_sigma, f.health_paper) for f in feats)))
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, 100 * h, color="C0", lw=2, label="health (model-based)")
    ax.fill_between(t, 100 * (h - 2 * sig), 100 * (h + 2 * sig), color="C0", alpha=0.25, label="±2σ")
    ax.plot(t, 100 * hp, color="C1", lw=1.2, label="paper's Eq. 13 (for comparison)")
    for level, thr, col in (("warning", cfg.alerts.warning, "gold"), ("alarm", cfg.alerts.alarm, "orange"),
                            ("critical", cfg.alerts.critical, "red")):
        ax.axhline(100 * thr, color=col, ls="--", lw=1, label=f"{level} threshold {thr:.0%}")
    unknown = [f.time - t_first for f in feats if f.state == "unknown"]
    if unknown:
        ax.plot(unknown, [-2.5] * len(unknown), "|", color="0.3", ms=8, label="window not judged (unknown)")
    for a in alerts:
        ax.axvline(a.time - t_first, color="red" if a.active else "green", lw=1, alpha=0.6)
        ax.annotate(f"{a.level if a.active else 'clear'} {a.location or ''}", (a.time - t_first, 111),
                    fontsize=8, rotation=90, va="top", ha="right")
    ax.set(xlabel="time since the first sample (s)", ylabel="spring-group health (%)", ylim=(-6, 112), title=title,
           xlim=(0, max(t[-1], 1.0) * 1.01))
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8)
    return fig


def _signals(sid: str, result: ReplayResult, capture: SignalCapture, feats: list[Features], t_first: float) -> Figure:
    cfg, snap = result.pipeline.cfg, result.snapshot(sid)
    res = Resonator(cfg.screen.drive_hz, snap.fs, cfg.pipeline.kalman_bandwidth_hz)
    if sid in capture.captured:
        alert, blocks = capture.captured[sid]
        end = alert.time
        what = f"up to the first alert ({alert.level} {alert.location} at {end - t_first:.1f} s)"
    else:
        blocks = list(capture.recent.get(sid, []))
        end = blocks[-1].t_end
        what = "at the end of the recording (no alert)"
    window = next((f for f in reversed(feats) if f.time <= end + 1e-6 and f.state != "unknown"), None)
    return signals_figure(sid, blocks, end, what, t_first, res, window)


def figures(result: ReplayResult, capture: SignalCapture) -> list[tuple[str, Figure]]:
    """Per screen with features: ``(<id>-health.png, figure)``, then signals and ellipses."""
    out = []
    for sid in result.screen_ids:
        feats = [f for f in result.features if f.screen_id == sid]
        if not feats:
            continue
        alerts = [a for a in result.alerts if a.screen_id == sid]
        t_first = result.snapshot(sid).t_first or feats[0].time
        title = health_title(sid, result.pipeline.summary(sid))
        out.append((f"{sid}-health.png", _health_figure(sid, feats, alerts, t_first, result.pipeline.cfg, title)))
        if capture.recent.get(sid):
            out.append((f"{sid}-signals.png", _signals(sid, result, capture, feats, t_first)))
        judged = [f for f in feats if f.state != "unknown"] or feats
        out.append((f"{sid}-ellipses.png", ellipse_figure(sid, judged[-1], result.pipeline.model)))
    return out


def write_plots(result: ReplayResult, capture: SignalCapture, directory: str | Path) -> list[Path]:
    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures(result, capture):
        fig.savefig(out_dir / name, dpi=110)
        written.append(out_dir / name)
    return written
