"""The paper's diagnosis, exactly as published (Cai et al. 2024, section 4.2 and Eq. 13).

Side from the sign of Δθz_pp (fault minus healthy): negative → feed (A, B),
positive → discharge (C, D). Corner from the sign of the long-axis slope of the
(θx, θz) ellipse (Tables 3, 4): feed + → A, − → B; discharge − → C, + → D.
Health from A = sqrt(x_pp² + y_pp² + z_pp²) in mm:

    Health_feed    = 1.108·exp(−((A − 5.425)/0.01894)²)
    Health_outfeed = 1.104·exp(−((A − 5.424)/0.01512)²)

A moves by only 0.33 % over the whole health range, so any change of load or
force breaks Eq. 13 (``../shared/paper/NOTES.md``); it is kept for comparison.

>>> round(eq13(3.8147e-3, 3.8487e-3, 0.0, "feed"), 3)   # Table 5, 100 %
0.999
>>> locate(-1e-6, -0.03)
('B', 'feed')
"""

from __future__ import annotations

import math

from ..constants import Side

__all__ = ["EQ13", "eq13", "locate"]

EQ13 = {"feed": (1.108, 5.425, 0.01894), "discharge": (1.104, 5.424, 0.01512)}  # paper, Eq. 13


def eq13(x_pp: float, y_pp: float, z_pp: float, side: str) -> float:
    """Eq. 13 health (fraction, unclipped; peaks at 1.108) from peak-to-peaks in metres."""
    a_mm = 1e3 * math.sqrt(x_pp**2 + y_pp**2 + z_pp**2)
    scale, centre, width = EQ13[side]
    return scale * math.exp(-(((a_mm - centre) / width) ** 2))


def locate(delta_theta_z_pp: float, slope_theta_x_theta_z: float) -> tuple[str, Side]:
    """Faulty group and side from the sign rules of section 4.2."""
    if delta_theta_z_pp < 0:
        return ("A" if slope_theta_x_theta_z > 0 else "B"), Side.FEED
    return ("D" if slope_theta_x_theta_z > 0 else "C"), Side.DISCHARGE
