"""One accelerometer screen's allowance for its sensors' sensitivity tolerance (``[sensors] sensitivity_tolerance``).

Per block (:meth:`Allowance.observe`), the :class:`~monitor.diagnosis.tolerance_check.ToleranceCheck` weighs
the good sensors' miss of one rigid motion in the rigid band (:func:`~monitor.dsp.fusion_error.misfit`,
against a good sensor's noise there: ``SENSOR_NOISE`` × the band's share); none while a good sensor settles,
the screen hardly moves (noise alone then fits, whatever the wiring) or the good sensors cannot observe six
motions. Per hop (:meth:`Allowance.covariance`), the fit gets the error covariance the tolerance makes in
the fused motion (:func:`~monitor.dsp.fusion_error.sensitivity_covariance`) only while the check finds the
good sensors within it; otherwise None, the plain fit.
"""

from __future__ import annotations

from collections.abc import Mapping, Set

import numpy as np

from ..diagnosis.tolerance_check import ToleranceCheck
from ..dsp.fusion import NO_MOUNTING, Fusion
from ..dsp.fusion_error import SENSOR_NOISE, misfit, sensitivity_covariance
from ..dsp.mounting import Mounting

__all__ = ["Allowance", "SPAN_VERDICTS"]

SPAN_VERDICTS = 2  # verdicts' worth (judge_s) of blocks whose median tells whether the good sensors are within it


class Allowance:
    """``tolerance`` (relative, per sensor axis; 0: never allowed for) of sensors with ``mountings``, judged over
    ``span_s`` of blocks."""

    def __init__(self, tolerance: float, span_s: float, mountings: Mapping[str, Mounting]):
        self.tolerance, self.mountings, self.check = tolerance, mountings, ToleranceCheck(span_s)
        self._turned: dict[tuple[str, ...], np.ndarray] = {}  # per good set: its mountings (fixed per screen)

    def reset(self) -> None:
        """A restart: the check starts afresh."""
        self.check.reset()

    def observe(self, fusion: Fusion, good: Set[str], t0: float, t_end: float, rigid: Mapping[str, np.ndarray],
                judged: bool) -> None:
        """The block from ``t0`` to ``t_end`` (UNIX s): the good sensors' readings ``rigid`` (name -> (3, n)
        m/s², in the rigid band); ``judged``: False while a good one settles or the screen hardly moves."""
        geometry, use = fusion.geometry, tuple(sorted(n for n in good if n in rigid))
        self.check.regard(use)
        if not self.tolerance or not judged or geometry.matrix(use) is None:
            return
        chi2 = misfit(np.concatenate([rigid[n] for n in use]), geometry.miss_basis(use), self._rotations(use),
                      self.tolerance, SENSOR_NOISE * fusion.rigid_share)
        self.check.update(t0, t_end, chi2, use)

    def covariance(self, fusion: Fusion, good: Set[str], z: np.ndarray) -> np.ndarray | None:
        """(6, 6) or None: see the module's doc; ``z`` (6,) complex, the window's fused motion (m, rad)."""
        geometry, use = fusion.geometry, self.check.good
        if not self.tolerance or not self.check.within or use != tuple(sorted(good)):
            return None
        f = geometry.matrix(use)
        return None if f is None else sensitivity_covariance(f, geometry.design(use), self._rotations(use), z,
                                                             self.tolerance)

    def state(self) -> str:
        """Whether the fit allows for the tolerance, and why ("": the setting is 0)."""
        return self.check.describe() if self.tolerance else ""

    def _rotations(self, use: tuple[str, ...]) -> np.ndarray:
        """(N, 3, 3): the mountings of sensors ``use``, their axes to the screen's (worked out once per set)."""
        r = self._turned.get(use)
        if r is None:
            r = self._turned[use] = np.array([self.mountings.get(n, NO_MOUNTING).rotation for n in use], float)
        return r
