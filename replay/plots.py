"""PNG plots of a replay: health over time, the six signals around an alert, the ellipses."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from monitor.constants import CHANNELS  # noqa: E402
from monitor.dsp.demod import WARMUP_PERIODS  # noqa: E402
from monitor.dsp.kalman import Resonator  # noqa: E402
from monitor.io.replay import ReplayResult  # noqa: E402
from monitor.pipeline.config import MonitorConfig  # noqa: E402
from monitor.physics.model import ScreenModel  # noqa: E402
from monitor.records import Alert, CentroidBlock, Features, Output  # noqa: E402

__all__ = ["SignalCapture", "write_plots"]

UNITS = {"x": "mm", "y": "mm", "z": "mm", "theta_x": "mrad", "theta_y": "mrad", "theta_z": "mrad"}


class SignalCapture:
    """Keeps the raw samples from ``before_s`` before to ``after_s`` after each screen's first alert."""

    def __init__(self, before_s: float = 3.0, after_s: float = 1.0):
        self.before_s, self.after_s = before_s, after_s
        self._recent: dict[str, deque[CentroidBlock]] = {}
        self.captured: dict[str, tuple[float, list[CentroidBlock]]] = {}  # id -> (alert time, blocks)

    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        q = self._recent.setdefault(block.screen_id, deque())
        q.append(block)
        while q and q[0].t_end < block.t_end - self.before_s - self.after_s:
            q.popleft()
        cap = self.captured.get(block.screen_id)
        if cap is not None and block.t0 <= cap[0] + self.after_s and (not cap[1] or block.t0 > cap[1][-1].t0):
            cap[1].append(block)

    def on_outputs(self, outputs: list[Output]) -> None:
        for o in outputs:
            if isinstance(o, Alert) and o.kind == "spring_fault" and o.active and o.screen_id not in self.captured:
                self.captured[o.screen_id] = (o.time, list(self._recent.get(o.screen_id, [])))


def write_plots(result: ReplayResult, capture: SignalCapture, directory: str | Path) -> list[Path]:
    out_dir = Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    cfg = result.pipeline.cfg
    for sid in result.screen_ids:
        feats = [f for f in result.features if f.screen_id == sid]
        if not feats:
            continue
        alerts = [a for a in result.alerts if a.screen_id == sid]
        snap = result.snapshot(sid)
        t_first = snap.t_first or feats[0].time
        written.append(_health_plot(sid, feats, alerts, t_first, cfg, out_dir))
        if sid in capture.captured:
            bw, fs = cfg.pipeline.kalman_bandwidth_hz, snap.fs
            res = Resonator(cfg.screen.drive_hz, fs, bw)
            settle = int(WARMUP_PERIODS * fs / (2 * np.pi * bw))  # two filter time constants
            written.append(_signals_plot(sid, *capture.captured[sid], t_first, res, settle, out_dir))
        written.append(_ellipse_plot(sid, feats, result.pipeline.model, out_dir))
    return written


def _health_plot(sid: str, feats: list[Features], alerts: list[Alert], t_first: float, cfg: MonitorConfig,
                 out_dir: Path) -> Path:
    t = np.array([f.time - t_first for f in feats])
    h = np.array([np.nan if f.health is None else f.health for f in feats])
    sig = np.array([np.nan if f.health_sigma is None else f.health_sigma for f in feats])
    hp = np.array([np.nan if f.health_paper is None else f.health_paper for f in feats])
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(t, 100 * h, color="C0", lw=2, label="health (model-based estimate)")
    ax.fill_between(t, 100 * (h - 2 * sig), 100 * (h + 2 * sig), color="C0", alpha=0.2, label="±2σ")
    ax.plot(t, 100 * hp, color="C1", lw=1, alpha=0.8, label="paper's Eq. 13")
    for level, thr, col in (("warning", cfg.alerts.warning, "gold"), ("alarm", cfg.alerts.alarm, "orange"),
                            ("critical", cfg.alerts.critical, "red")):
        ax.axhline(100 * thr, color=col, ls="--", lw=1, label=f"{level} {thr:.0%}")
    unknown = [f.time - t_first for f in feats if f.state == "unknown"]
    if unknown:
        ax.plot(unknown, [2] * len(unknown), "|", color="grey", label="unknown (not steady)")
    for a in alerts:
        ax.axvline(a.time - t_first, color="red" if a.active else "green", lw=1, alpha=0.6)
        ax.annotate(f"{a.level if a.active else 'clear'} {a.location or ''}", (a.time - t_first, 112),
                    fontsize=8, rotation=90, va="top", ha="right")
    ax.set(xlabel="time since the first sample (s)", ylabel="spring-group health (%)", ylim=(0, 115),
           title=f"{sid}: health of the faulty spring group")
    ax.legend(loc="lower left", fontsize=8, ncol=2)
    fig.tight_layout()
    path = out_dir / f"{sid}-health.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _signals_plot(sid: str, alert_time: float, blocks: list[CentroidBlock], t_first: float, res: Resonator,
                  settle: int, out_dir: Path) -> Path:
    data = np.concatenate([b.data for b in blocks], axis=1)
    t = np.concatenate([b.t0 + np.arange(b.n) / b.fs for b in blocks]) - t_first
    smooth, _ = res.run(data, None)  # the pipeline's Kalman smoothing, for the eye
    fig, axes = plt.subplots(6, 1, figsize=(10, 9), sharex=True)
    for ax, ch, row, sm in zip(axes, CHANNELS, data, smooth.real):
        ax.plot(t, 1e3 * row, lw=0.5, color="0.7", label="raw")
        ax.plot(t[settle:], 1e3 * sm[settle:], lw=0.9, color="C0", label="Kalman-smoothed")
        ax.set_ylabel(f"{ch} ({UNITS[ch]})", fontsize=8)
        ax.axvline(alert_time - t_first, color="red", lw=1)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[0].set_title(f"{sid}: the six centroid signals around the first alert (red line)")
    axes[-1].set_xlabel("time since the first sample (s)")
    fig.tight_layout()
    path = out_dir / f"{sid}-signals.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _ellipse_plot(sid: str, feats: list[Features], model: ScreenModel, out_dir: Path) -> Path:
    steady = [f for f in feats if f.state != "unknown"]
    now = (steady or feats)[-1]
    z_now = np.array([complex(*now.phasor[c]) for c in CHANNELS])
    healthy = model.harmonic()
    healthy = healthy * (z_now[0] / healthy[0])  # the healthy model at this window's amplitude and phase
    phi = np.linspace(0, 2 * np.pi, 200)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, ch in zip(axes, ("theta_x", "theta_y")):
        i, j = CHANNELS.index("theta_z"), CHANNELS.index(ch)
        for z, label, col in ((healthy, "healthy (model)", "C2"), (z_now, f"now ({now.state})", "C3")):
            ax.plot(1e6 * (z[i] * np.exp(1j * phi)).real, 1e6 * (z[j] * np.exp(1j * phi)).real, color=col,
                    label=label)
        ax.set(xlabel="θz (µrad)", ylabel=f"{ch.replace('theta_', 'θ')} (µrad)",
               title=f"({ch.replace('theta_', 'θ')}, θz) Lissajous ellipse")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{sid}: long-axis slopes θx-θz {now.slope_theta_x_theta_z:+.4f}, "
                 f"θy-θz {now.slope_theta_y_theta_z:+.4f} (location {now.location or '-'})")
    fig.tight_layout()
    path = out_dir / f"{sid}-ellipses.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
