"""The screen page's pictures of motion: the six smoothed signals of the last seconds and the ellipses.

Per block the daemon only keeps a reference to the block (:class:`SignalTail`,
a few seconds, one contiguous run); the Kalman smoothing (the pipeline's own
resonator, as ``replay --plot`` draws it) runs only when a page asks, at most
about once a second per open page.

>>> import numpy as np
>>> from monitor.records import CentroidBlock
>>> tail = SignalTail(keep_s=1.0)
>>> t = np.arange(3000) / 1000.0
>>> wave = np.tile(1e-3 * np.sin(2 * np.pi * 16.167 * t), (6, 1))
>>> for i in range(30):
...     tail.add(CentroidBlock("s1", i, i * 0.1, 1000.0, wave[:, i * 100:(i + 1) * 100]))
>>> len(tail.blocks), tail.blocks[0].t0
(10, 2.0)
>>> sig = smoothed(tail.blocks, 16.167, 1.0, show_s=0.5, points=100)
>>> len(sig["t"]), round(max(sig["x"]), 1)
(100, 1.0)
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from ...constants import CHANNELS
from ...dsp.demod import WARMUP_PERIODS
from ...dsp.kalman import Resonator
from ...records import CentroidBlock, Features

__all__ = ["SignalTail", "smoothed", "ellipses", "SCALE"]

SCALE = {"x": 1e3, "y": 1e3, "z": 1e3, "theta_x": 1e3, "theta_y": 1e3, "theta_z": 1e3}  # to mm and mrad


class SignalTail:
    """The last ``keep_s`` of one screen's accepted blocks (a gap or a new rate starts afresh)."""

    def __init__(self, keep_s: float = 3.0):
        self.keep_s = keep_s
        self.blocks: deque[CentroidBlock] = deque()

    def add(self, block: CentroidBlock) -> None:
        last = self.blocks[-1] if self.blocks else None
        if last is not None and (last.fs != block.fs or abs(block.t0 - last.t_end) > 1.5 / block.fs):
            self.blocks.clear()
        self.blocks.append(block)
        while self.blocks and self.blocks[0].t_end < block.t_end - self.keep_s:
            self.blocks.popleft()


@lru_cache(maxsize=16)
def _resonator(f0_hz: float, fs: float, bandwidth_hz: float) -> Resonator:
    return Resonator(f0_hz, fs, bandwidth_hz)


def smoothed(blocks: Sequence[CentroidBlock], drive_hz: float, bandwidth_hz: float, show_s: float = 2.0,
             points: int = 500) -> dict[str, list[float]]:
    """The Kalman-smoothed six channels (mm, mrad) of the last ``show_s`` after the filter settled,
    about ``points`` of them; ``t``: s before the last sample. Empty lists without data."""
    if not blocks:
        return {"t": [], **{ch: [] for ch in CHANNELS}}
    fs = blocks[-1].fs
    data = np.concatenate([b.data for b in blocks], axis=1)
    z, _ = _resonator(drive_hz, fs, bandwidth_hz).run(data, None)
    settle = int(WARMUP_PERIODS * fs / (2 * np.pi * bandwidth_hz))
    start = max(settle, data.shape[1] - int(show_s * fs))
    step = max(1, (data.shape[1] - start) // points)
    idx = np.arange(data.shape[1] - 1, start - 1, -step)[::-1]
    out = {"t": np.round((idx - (data.shape[1] - 1)) / fs, 4).tolist()}
    for ch, row in zip(CHANNELS, z.real):
        out[ch] = np.round(SCALE[ch] * row[idx], 6).tolist()  # to 1 nm, 1 nrad: what a page can show
    return out


def _ring(zh: complex, zv: complex, n: int) -> list[list[float]]:
    """The ellipse (Re(zh e^{iφ}), Re(zv e^{iφ})) in µrad, closed."""
    phi = np.linspace(0.0, 2 * np.pi, n)
    rot = np.exp(1j * phi)
    return [np.round(1e6 * (zh * rot).real, 4).tolist(), np.round(1e6 * (zv * rot).real, 4).tolist()]


def ellipses(f: Features | None, healthy: np.ndarray, n: int = 73) -> dict[str, Any]:
    """The (θx, θz) and (θy, θz) Lissajous ellipses of the last window and of the healthy model at its
    amplitude and phase (µrad, θz horizontal), with the long-axis slopes of the features."""
    if f is None or not f.phasor:
        return {}
    z = np.array([complex(*f.phasor[c]) for c in CHANNELS])
    if not all(math.isfinite(abs(v)) for v in z) or abs(healthy[0]) == 0:
        return {}
    ref = healthy * (z[0] / healthy[0])  # the healthy model at this window's amplitude and phase
    iz = CHANNELS.index("theta_z")
    out: dict[str, Any] = {"state": str(f.state), "time": f.time}
    for ch, slope in (("theta_x", f.slope_theta_x_theta_z), ("theta_y", f.slope_theta_y_theta_z)):
        j = CHANNELS.index(ch)
        out[ch] = {"now": _ring(z[iz], z[j], n), "healthy": _ring(ref[iz], ref[j], n), "slope": slope}
    return out
