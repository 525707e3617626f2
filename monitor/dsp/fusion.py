"""Accelerometers into the six centroid motions, block by block, and how far each sensor disagrees.

Per block of one screen: each sensor's readings are corrected for its mounting
(:class:`~monitor.dsp.mounting.Mounting`), gravity and offsets are removed by a
2nd-order Butterworth high-pass (``highpass_hz``, well below the running
frequency; its state runs on across blocks, so block boundaries leave no
trace), and the sensors in the good set are fused by rigid-body least squares
(:mod:`~monitor.physics.rigid_body`). For the sensor check it measures how far a
set of sensors is from one rigid motion (:meth:`Fusion.residual`) and how well
the others predict one sensor (:meth:`Fusion.prediction`), as energies of the
miss and of the fit: :class:`Disagreement`. It measures that in the band where
the box moves as one rigid body: around the running speed, ``RIGID_BAND`` × the
design speed (a 4th-order Butterworth band-pass on the high-passed readings, for
the check only; a rigid fit is the same through any filter all sensors share).
Elsewhere a real box is not rigid: each sensor also reads its side plate's own
modes and the knock of a rock near it, which no rigid motion of the others
predicts; judged over the whole band, a plate mode of 2 m/s² RMS left no
sensor set agreeing (so no fault was ever named) and a knock every 5 s left its
sensor out for good; judged below 3 × the speed, so did a plate mode at 2.5 ×.

The fused accelerations leave as displacements at the design frequency ω_d,
``q = −a / ω_d²`` divided by the high-pass's gain there: exact at ω_d, and the
pipeline refers the running frequency's phasor back by ``(ω_d/ω)²``
(:func:`~monitor.dsp.window.amplitudes`). The high-pass turns every channel by
the same few degrees, which the diagnosis does not see (no phase reference).

>>> import numpy as np
>>> from monitor.physics.rigid_body import design
>>> r = np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5], [-2.2, 0.2, -1.5]])
>>> t = np.arange(2000) / 1000.0
>>> q = np.outer([20.0, 18.0, 0.0, 0.0, 0.0, 1.4], np.sin(2 * np.pi * 16 * t))
>>> a = (design(r) @ q).reshape(4, 3, -1) + np.array([0.0, -9.81, 0.0])[:, None]   # gravity too
>>> f = Fusion(1000.0, 16.0, highpass_hz=1.0)
>>> clean = f.clean(("fl", "fr", "dl", "dr"), r, a, {}).readings
>>> good = {"fl", "fr", "dl", "dr"}
>>> x = f.fuse(clean, good)[:, 1000:] * -(2 * np.pi * 16) ** 2     # back to m/s², after the settling
>>> np.round(np.ptp(x, axis=1), 2).tolist(), round(f.residual(clean, good).ratio, 6), f.prediction(clean, "fl", good).ratio < 1e-6
([40.0, 36.0, 0.0, 0.0, 0.0, 2.8], 0.0, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Set
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.signal import butter, sosfilt, sosfilt_zi, sosfreqz

from .mounting import Mounting
from .geometry import Geometry

__all__ = ["Fusion", "Disagreement", "Cleaned"]

NO_MOUNTING = Mounting()
RATTLE_ABOVE = 6.0  # × the design speed (at most 0.35 fs, at least 3×): the band in which a rattle shows
RIGID_BAND = (0.7, 1.4)  # × the design speed (at most 0.4 fs): the band in which the sensors are judged (rigid box)


@dataclass(frozen=True)
class Disagreement:
    """One sensor over one block: energy of its reading minus what the others predict, of the
    prediction and of the reading itself (m²/s⁴ · samples); ``ratio`` = √(miss ÷ predicted)."""

    miss: float
    predicted: float
    own: float

    @property
    def ratio(self) -> float:
        return math.sqrt(self.miss / self.predicted) if self.predicted > 0 else math.inf if self.miss > 0 else 0.0


class Cleaned(NamedTuple):
    """One block of each sensor (by name): its corrected, high-passed reading (3, n) m/s², the mean of what
    the high-pass removed (gravity and offset, (3,) m/s²), its energy above ``RATTLE_ABOVE`` × the speed
    per sample in each cycle of the speed that ended in the block ((m/s²)², cycles running on across
    blocks, so maybe none; none at all when the band lies beyond 0.35 fs), and its reading in the rigid band (3, n) m/s², ``RIGID_BAND``
    × the speed (the reading itself when the rate leaves no room above that band)."""

    readings: dict[str, np.ndarray]
    dc: dict[str, np.ndarray]
    hf: dict[str, np.ndarray]
    rigid: dict[str, np.ndarray]


class Fusion:
    """The fusion of one screen's sensors at sampling rate ``fs`` (Hz); ``drive_hz``: the design speed."""

    def __init__(self, fs: float, drive_hz: float, highpass_hz: float = 1.0):
        self.sos = butter(2, highpass_hz, "highpass", fs=fs, output="sos")
        self._zi0 = sosfilt_zi(self.sos)  # (sections, 2): steady state for a unit step
        gain = abs(sosfreqz(self.sos, worN=[drive_hz], fs=fs)[1][0])
        self.to_displacement = -1.0 / (2 * math.pi * drive_hz) ** 2 / gain
        self._state: dict[str, np.ndarray] = {}  # per sensor: (sections, 3, 2) filter state
        self.geometry = Geometry()
        hf_hz = min(RATTLE_ABOVE * drive_hz, 0.35 * fs)  # what a rigid box at the speed does not make (impacts)
        self._hf_sos = butter(4, hf_hz, "highpass", fs=fs, output="sos") if hf_hz >= 3 * drive_hz else None
        self._hf_state: dict[str, np.ndarray] = {}
        self._hf_open: dict[str, np.ndarray] = {}  # per sensor: [energy, samples] of its cycle not yet ended
        self._cycle = max(1, round(fs / drive_hz))  # samples in one cycle of the design speed
        rigid_hz = [k * drive_hz for k in RIGID_BAND]
        self._rigid_sos = butter(4, rigid_hz, "bandpass", fs=fs, output="sos") if rigid_hz[1] <= 0.4 * fs else None
        # the share of white noise's RMS that the rigid band keeps
        self.rigid_share = 1.0 if self._rigid_sos is None else math.sqrt((rigid_hz[1] - rigid_hz[0]) / (fs / 2))
        self._rigid_state: dict[str, np.ndarray] = {}

    def reset(self) -> None:
        """Forget the filters (start, gap, new rate): the next block starts them afresh."""
        for state in (self._state, self._hf_state, self._hf_open, self._rigid_state):
            state.clear()

    def keep(self, names: Set[str]) -> None:
        """Forget every sensor but ``names`` (the others were taken off the unit): position and filters."""
        gone = [n for n in self.geometry.positions if n not in names]
        self.geometry.drop(gone)
        for name in gone:
            for state in (self._state, self._hf_state, self._hf_open, self._rigid_state):
                state.pop(name, None)

    def clean(self, names: tuple[str, ...], positions: np.ndarray, data: np.ndarray,
              mountings: Mapping[str, Mounting]) -> Cleaned:
        """One block's readings ``data`` (N, 3, n) m/s² of sensors ``names`` at ``positions`` (N, 3) m,
        corrected and high-passed: name -> (3, n) m/s² in the screen's axes; with what that took off each.
        Each filter runs once over all the sensors (their states stacked): the same numbers as sensor by
        sensor, at a quarter of the calls on four sensors."""
        for name in self.geometry.learn(names, positions):  # a new sensor, or one moved: its filters afresh
            for state in (self._state, self._hf_state, self._hf_open, self._rigid_state):
                state.pop(name, None)
        x = np.stack([mountings.get(name, NO_MOUNTING).correct(raw) for name, raw in zip(names, data)])
        # start in the steady state of the first sample: offsets leave no transient
        y = _filtered(self.sos, self._state, names, x, lambda i: self._zi0[:, None, :] * x[i, None, :, :1])
        dc = np.mean(x - y, axis=2)  # what the high-pass took: gravity and offset
        out = Cleaned(dict(zip(names, y)), dict(zip(names, dc)), {}, {})
        if self._hf_sos is not None:
            out.hf.update(self._cycles(names, np.sum(_filtered(self._hf_sos, self._hf_state, names, y) ** 2, axis=1)))
        rigid = y if self._rigid_sos is None else _filtered(self._rigid_sos, self._rigid_state, names, y)
        out.rigid.update(zip(names, rigid))
        return out

    def fuse(self, clean: Mapping[str, np.ndarray], good: Set[str]) -> np.ndarray | None:
        """(6, n) centroid displacements at the design frequency from the good sensors (None: they
        cannot observe all six motions)."""
        use = tuple(n for n in clean if n in good)
        f = self.geometry.matrix(use)
        return None if f is None else self.to_displacement * (f @ np.concatenate([clean[n] for n in use]))

    def residual(self, clean: Mapping[str, np.ndarray], use: Set[str]) -> Disagreement | None:
        """How far sensors ``use`` are from one rigid motion: the least-squares fit's miss (None: they
        leave no redundancy, i.e. they cannot observe six motions with three readings to spare)."""
        names = tuple(sorted(n for n in clean if n in use))
        f = self.geometry.matrix(names) if len(names) >= 3 else None
        if f is None:
            return None
        x = np.concatenate([clean[n] for n in names])
        fit = self.geometry.design(names) @ (f @ x)
        return Disagreement(_energy(x - fit), _energy(fit), _energy(x))

    def rocking(self, clean: Mapping[str, np.ndarray], use: Set[str]) -> float | None:
        """How much the motion sensors ``use`` see rocks: RMS of z, θx and θy (at the layout's lever arms)
        ÷ RMS of x and y. A screen rocks little; a bad sensor taken as good makes it rock a lot."""
        names = tuple(sorted(n for n in clean if n in use))
        f = self.geometry.matrix(names)
        if f is None:
            return None
        sq = np.square(f @ np.concatenate([clean[n] for n in names]))
        e, (lever_x, lever_z) = np.add.reduce(sq, axis=1), self.geometry.levers(names)
        rock = e[2] + lever_z**2 * e[3] + lever_x**2 * e[4]
        return float(np.sqrt(rock / max(float(np.add.reduce(sq[0] + sq[1])), 1e-300)))

    def prediction(self, clean: Mapping[str, np.ndarray], name: str, use: Set[str]) -> Disagreement | None:
        """Sensor ``name`` against the motion the sensors ``use`` (without it) see; None: they cannot
        observe six motions."""
        others = tuple(sorted(n for n in clean if n in use and n != name))
        f = self.geometry.matrix(others)
        if f is None:
            return None
        pred = self.geometry.design((name,)) @ (f @ np.concatenate([clean[n] for n in others]))
        x = clean[name]
        return Disagreement(_energy(x - pred), _energy(pred), _energy(x))

    def moved(self, names: tuple[str, ...], positions: np.ndarray) -> str:
        """The first of ``names`` whose position (N, 3) m differs from the one it had (by over 1 µm), as
        ``name (old) -> (new)``; "" when none does (the contract: the same positions block to block)."""
        for name, pos in zip(names, positions):
            old = self.geometry.positions.get(name)
            if old is not None and np.max(np.abs(np.subtract(old, pos))) > 1e-6:
                return f"{name} ({', '.join(f'{v:g}' for v in old)}) -> ({', '.join(f'{v:g}' for v in pos)})"
        return ""

    def _cycles(self, names: tuple[str, ...], hf: np.ndarray) -> dict[str, np.ndarray]:
        """The energy per sample ``hf`` (N, n) of sensors ``names`` as each one's energy per sample in each cycle
        of the speed that ends in this block; a cycle a block's end cuts goes on into the next block (the sensors
        whose cycles stand alike, as a fleet's usually do, in one pass). Cut at the blocks' ends, a block shorter
        than a cycle (37 samples at 2560 Hz) was a 'cycle' of its own, and a loose sensor's one impact per cycle
        fell in a quarter of them: its typical cycle showed no rattle."""
        opened = [self._hf_open.get(name, np.zeros(2)) for name in names]
        into = [int(o[1]) for o in opened]  # samples of each sensor's open cycle
        out, n = {}, hf.shape[1]
        for k in sorted(set(into)):
            rows = [i for i, kk in enumerate(into) if kk == k]
            ends = np.arange(self._cycle - k, n + 1, self._cycle)  # samples into the block where one ends
            total = np.array([opened[i][0] for i in rows])[:, None] + np.cumsum(hf[rows], axis=1)
            closed = total[:, ends - 1]
            left = total[:, -1] - (closed[:, -1] if ends.size else 0.0)
            per = np.concatenate([closed[:, :1], closed[:, 1:] - closed[:, :-1]], axis=1) / self._cycle
            for j, i in enumerate(rows):
                self._hf_open[names[i]] = np.array([left[j], (k + n) % self._cycle])
                out[names[i]] = per[j]
        return out

def _energy(x: np.ndarray) -> float:
    """Σ x² (as ``np.sum(x**2)``, without its wrapper)."""
    return float(np.add.reduce(np.square(x), axis=None))


def _filtered(sos: np.ndarray, states: dict[str, np.ndarray], names: tuple[str, ...], x: np.ndarray,
              start: Callable[[int], np.ndarray] | None = None) -> np.ndarray:
    """``x`` (N, 3, n) of sensors ``names`` through the filter ``sos`` in one call, each sensor's state
    (sections, 3, 2) carried in ``states``; a sensor without one starts at ``start(its index)``, or at rest."""
    zi = np.stack([states[n] if n in states else start(i) if start is not None else np.zeros((sos.shape[0], 3, 2))
                   for i, n in enumerate(names)], axis=1)
    y, zf = sosfilt(sos, x, axis=-1, zi=zi)
    states.update((n, zf[:, i]) for i, n in enumerate(names))
    return y
