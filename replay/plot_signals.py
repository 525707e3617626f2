"""The signals figure of a replay: a few cycles of the six signals, raw and Kalman-smoothed, with the
(θx, θz) and (θy, θz) ellipses of the same span beside them; and the ellipses of the healthy model
against the last window's."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from monitor.constants import CHANNELS
from monitor.dsp.kalman import Resonator
from monitor.physics.model import ScreenModel, ellipse_slope
from monitor.records import CentroidBlock, Features

__all__ = ["signals_figure", "ellipse_figure", "SPAN_S", "WARMUP_S"]

SPAN_S = 0.3  # s of signal shown: about five cycles at 16 Hz
WARMUP_S = 1.0  # s the smoother runs before the span, so raw and smoothed start together (about 6 time constants)
UNITS = {"x": "mm", "y": "mm", "z": "mm", "theta_x": "mrad", "theta_y": "mrad", "theta_z": "mrad"}
LABEL = {"x": "x", "y": "y", "z": "z", "theta_x": "θx", "theta_y": "θy", "theta_z": "θz"}


def _span(blocks: list[CentroidBlock], end: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Samples up to ``end`` (time, data (6, n)) and the index where the shown span starts."""
    data = np.concatenate([b.data for b in blocks], axis=1)
    t = np.concatenate([b.t0 + np.arange(b.n) / b.fs for b in blocks])
    keep = t <= end
    t, data = t[keep], data[:, keep]
    return t, data, int(np.searchsorted(t, end - SPAN_S))


def signals_figure(sid: str, blocks: list[CentroidBlock], end: float, what: str, t_first: float,
                   res: Resonator, window: Features | None) -> Figure:
    """``what`` says which span this is (e.g. ``up to the first alert (alarm B at 30.3 s)``); ``window``: the
    analysis window that ends nearest before ``end``, whose ellipse slopes are drawn beside."""
    t, data, start = _span(blocks, end)
    smooth = res.run(data, None)[0].real[:, start:]  # the pipeline's Kalman smoothing, warmed up before the span
    t, data = t[start:] - t_first, data[:, start:]
    fig = Figure(figsize=(13, 9), layout="constrained")
    grid = fig.add_gridspec(1, 2, width_ratios=(2.3, 1))
    left, right = fig.add_subfigure(grid[0]), fig.add_subfigure(grid[1])  # each lays out its own panels
    axes = left.subplots(6, 1, sharex=True)
    for ax, ch, raw, sm in zip(axes, CHANNELS, data, smooth):
        ax.plot(t, 1e3 * raw, lw=0.7, color="0.65", label="raw samples")
        ax.plot(t, 1e3 * sm, lw=1.4, color="C0", label="Kalman-smoothed")
        ax.set_ylabel(f"{LABEL[ch]} ({UNITS[ch]})")
        ax.set_xlim(t[0], t[-1])
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time since the first sample (s)")
    for ax, ch in zip(right.subplots(2, 1), ("theta_x", "theta_y")):
        _span_ellipse(ax, smooth, ch, window, t_first)
    left.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=2)
    left.suptitle(f"{sid}: the six centroid signals, {1e3 * SPAN_S:.0f} ms {what}", x=0.02, ha="left")
    return fig


def _span_ellipse(ax: Axes, smooth: np.ndarray, ch: str, window: Features | None, t_first: float) -> None:
    """The span's smoothed ellipse and, through its centre, the long axis of the analysis window."""
    z, v = 1e6 * smooth[CHANNELS.index("theta_z")], 1e6 * smooth[CHANNELS.index(ch)]
    ax.plot(z, v, color="C0", lw=1.2, label="smoothed, this span")
    slope = None if window is None else getattr(window, f"slope_{ch}_theta_z")
    if window is not None and slope is not None:
        reach = float(np.abs(z - z.mean()).max())
        ax.plot(z.mean() + np.array([-reach, reach]), v.mean() + slope * np.array([-reach, reach]), color="C3",
                ls="--", lw=1.2, label=f"long axis, slope {slope:+.4f}\n(window ending {window.time - t_first:.1f} s)")
    ax.set(xlabel="θz (µrad)", ylabel=f"{LABEL[ch]} (µrad)", title=f"({LABEL[ch]}, θz) ellipse")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2))


def ellipse_figure(sid: str, now: Features, model: ScreenModel) -> Figure:
    """The healthy model's ellipses beside the last judged window's, with their long-axis slopes."""
    z_now = np.array([complex(*now.phasor[c]) for c in CHANNELS])
    healthy = model.harmonic()
    healthy = healthy * (z_now[0] / healthy[0])  # the healthy model at this window's amplitude and phase
    phi = np.linspace(0, 2 * np.pi, 200)
    iz = CHANNELS.index("theta_z")
    fig = Figure(figsize=(12, 5), layout="constrained")
    for ax, ch in zip(fig.subplots(1, 2), ("theta_x", "theta_y")):
        j = CHANNELS.index(ch)
        for z, label, col in ((healthy, "healthy (model)", "C2"), (z_now, f"last window ({now.state})", "C3")):
            ax.plot(1e6 * (z[iz] * np.exp(1j * phi)).real, 1e6 * (z[j] * np.exp(1j * phi)).real, color=col,
                    label=f"{label}, slope {ellipse_slope(z[iz], z[j]):+.4f}")
        ax.set(xlabel="θz (µrad)", ylabel=f"{LABEL[ch]} (µrad)", title=f"({LABEL[ch]}, θz) Lissajous ellipse")
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13))
        ax.grid(alpha=0.3)
    where = f"location {now.location}" if now.state == "faulty" else now.state
    fig.suptitle(f"{sid}: ellipses of the last judged window ({where}); healthy model for comparison")
    return fig
