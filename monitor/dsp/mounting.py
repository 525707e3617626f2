"""How one accelerometer is mounted: its calibrated sensitivity and its orientation on the box.

A sensor reads ``s · Rᵀ a`` along its own axes, with ``a`` the acceleration in the
screen's axes, ``R`` the rotation from the sensor's axes to the screen's and ``s``
each axis's sensitivity ÷ the nominal one the acquisition unit applied (from the
calibration certificate). :meth:`Mounting.correct` undoes both.

>>> import numpy as np
>>> m = Mounting(sensitivity=(1.02, 1.0, 1.0), rotation=((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
>>> m.correct(np.array([[0.0], [-2.0], [3.0]])).ravel().tolist()   # sensor turned 90° about Z
[2.0, 0.0, 3.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Mounting", "IDENTITY"]

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class Mounting:
    """``sensitivity``: per sensor axis, actual ÷ nominal; ``rotation``: sensor axes → screen axes."""

    sensitivity: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rotation: tuple[tuple[float, float, float], ...] = IDENTITY

    def correct(self, raw: np.ndarray) -> np.ndarray:
        """(3, n) readings along the sensor's axes → (3, n) m/s² along the screen's axes."""
        scaled = raw / np.asarray(self.sensitivity)[:, None]
        return scaled if self.rotation == IDENTITY else np.asarray(self.rotation) @ scaled
