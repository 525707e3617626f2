"""Commissioning: an operator's act that teaches the monitor this screen's healthy motion.

While a screen commissions (``baseline = "learn"``), every steady hop's window
(complex amplitudes, noise, running speed) is kept; a window the nominal model
calls faulty refuses the commissioning (it is never learned from a screen that is
already faulty). Once ``needed_s`` of steady running are in, the windows are
calibrated (:func:`monitor.diagnosis.as_built.calibrate`). Commissioning is
refused when, in most windows, one weakened group explains a large share of how
the screen differs from the drawing at a low health (a fault as-built asymmetry
does not look like), and when even the calibrated model does not explain the
windows. Faults smaller than a screen's as-built asymmetry cannot be told from it
while commissioning: commission a screen whose springs are known good. The result is a
learned :class:`~monitor.diagnosis.baseline.Baseline` that carries the
calibration, the θz_pp reference of the paper's side rule and how far the screen
is from its drawing.

>>> c = Commissioning(needed_s=4.0, hop_s=2.0)
>>> c.update("unknown", None), c.progress()
(False, 'learning (0 of 4 s of steady running)')
>>> c.update("faulty", None, "group B 60%"), c.progress()
(False, 'refused: the screen looked faulty against the model (group B 60%)')
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..constants import BaselineSource, State
from .as_built import Window, calibrate, deviation
from .baseline import Baseline
from .estimator import ModelEstimator

__all__ = ["Commissioning", "MAX_CALIBRATED_CHI2"]

MAX_CALIBRATED_CHI2 = 50.0  # median χ²/dof the calibration may leave on its own windows
# a weakened group that explains this share of what the nominal model misses, at this health or less, in
# most windows, is a fault, not as-built asymmetry (healthy as-built screens: 5-10 % at any "health")
FAULT_EXPLAINS, FAULT_HEALTH = 0.3, 0.6


@dataclass
class Commissioning:
    """Collects steady healthy windows until ``needed_s`` (s) of them are in."""

    needed_s: float
    hop_s: float
    windows: list[Window] = field(default_factory=list)
    refused: str = ""  # why commissioning stopped without a baseline ("" while it goes on)

    @property
    def seconds(self) -> float:
        """Steady healthy running collected so far, s."""
        return len(self.windows) * self.hop_s

    def update(self, state: str, window: Window | None, fault_note: str = "", unexplained: bool = False) -> bool:
        """Feed one hop (``window`` None when it was not steady); True once enough is in.

        ``unexplained``: the hop is unknown only because the nominal model does not fit it (steady
        running of a screen far from its drawing, or seen through miscalibrated sensors): learned too.
        """
        if self.refused or (state == State.UNKNOWN and not unexplained):
            return False
        if state == State.FAULTY:
            self.refused = f"the screen looked faulty against the model ({fault_note})"
            return False
        if window is None:
            return False
        self.windows.append(window)
        return self.seconds >= self.needed_s - 1e-9

    def finish(self, est: ModelEstimator, time: float) -> Baseline | None:
        """The learned baseline (None, with ``refused`` set, when the calibration does not hold)."""
        suspect = self._looks_faulty()
        if suspect:
            self.refused = suspect
            return None
        try:
            cal, chi2 = calibrate(est, self.windows)
        except np.linalg.LinAlgError:
            self.refused = f"its {len(self.windows)} windows cannot be calibrated from (too few, or all alike)"
            return None
        if not np.isfinite(chi2) or chi2 > MAX_CALIBRATED_CHI2:
            self.refused = (f"even the calibrated model leaves chi2/dof {chi2:.0f} on the commissioning "
                            f"windows (at most {MAX_CALIBRATED_CHI2:.0f}): the screen did not run steadily")
            return None
        theta_z_pp = float(np.mean([2 * abs(w.z[5]) for w in self.windows]))
        return Baseline(BaselineSource.LEARNED, theta_z_pp, self.seconds, time, cal, deviation(est, cal), chi2)

    def _looks_faulty(self) -> str:
        """Why the windows look like a fault the nominal model can tell from as-built asymmetry, or ""."""
        groups = [w.group for w in self.windows]
        group = max(set(groups), key=groups.count)
        same = [w for w in self.windows if w.group == group]
        explained = float(np.median([w.explained for w in same]))
        health = float(np.median([w.health for w in same]))
        if len(same) > len(self.windows) / 2 and explained >= FAULT_EXPLAINS and health <= FAULT_HEALTH:
            return (f"the screen looked faulty: a weak group {group} (about {health:.0%}) explains {explained:.0%} "
                    f"of how it differs from the drawing; check the springs before commissioning")
        return ""

    def progress(self) -> str:
        """One line for the Features and the status reply."""
        if self.refused:
            return f"refused: {self.refused}"
        return f"learning ({self.seconds:.0f} of {self.needed_s:.0f} s of steady running)"
