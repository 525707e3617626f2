"""The paper's results recomputed by the model (``python -m monitor paper``).

Tables 2 and 5, the slope signs of Tables 3 and 4, the sign of Δθz_pp, and the
section 5 validation (the paper's Eq. 13 on the model's responses) beside the
paper's own figures (:data:`monitor.physics.paper.PAPER`). Text formatting is
:mod:`monitor.apps.paper_report`'s.
"""

from __future__ import annotations

import math
from typing import Any

from ..constants import GROUPS, SIDE
from ..physics.model import ScreenModel, ellipse_slope, peak_to_peak
from ..physics.paper import PAPER, SIDE_GROUP, sign, time_domain_table2
from .paper_method import eq13

__all__ = ["reproduce"]


def reproduce(model: ScreenModel | None = None) -> dict[str, Any]:
    """All the paper's results recomputed by the model; see the README for the keys."""
    model = model or ScreenModel()
    y0 = model.harmonic()
    t2 = time_domain_table2(model)
    t2["delta_m"] = model.delta_m
    harmonic_pp = peak_to_peak(y0)
    table5 = []
    for side, group in SIDE_GROUP.items():
        for h in PAPER["table5_health"]:
            pp = peak_to_peak(model.harmonic({group: h}))
            table5.append({"side": side, "health": h, "x_pp_m": float(pp[0]),
                           "y_pp_m": float(pp[1]), "z_pp_m": float(pp[2])})
    slopes, consistent = {}, True
    for g in GROUPS:
        signs = set()
        for h in (0.9, 0.65, 0.2):
            y = model.harmonic({g: h})
            signs.add((sign(ellipse_slope(y[5], y[3])), sign(ellipse_slope(y[5], y[4]))))
        consistent &= len(signs) == 1
        sx, sy = signs.pop()
        slopes[g] = {"theta_x_theta_z": sx, "theta_y_theta_z": sy}
    dz = {side: sign(abs(model.harmonic({g: 0.65})[5]) - abs(y0[5])) for side, g in SIDE_GROUP.items()}
    validation = []
    for g, h, paper_est in PAPER["validation"]:
        pp = peak_to_peak(model.harmonic({g: h}))
        validation.append({"group": g, "health": h, "estimated": eq13(pp[0], pp[1], pp[2], SIDE[g]),
                           "paper_estimated": paper_est})
    freqs, _ = model.modes()
    return {
        "table2": t2,
        "table2_harmonic": {"x_pp_m": float(harmonic_pp[0]), "y_pp_m": float(harmonic_pp[1]),
                            "theta_z_pp_deg": math.degrees(harmonic_pp[5]),
                            "main_frequency_hz": model.params.drive_hz},
        "table5": table5,
        "slope_signs": slopes,
        "slope_signs_same_for_all_health": consistent,
        "delta_theta_z_sign": dz,
        "validation": validation,
        "natural_frequencies_hz": [float(f) for f in freqs],
        "paper": {"table2": PAPER["table2"], "slope_signs": PAPER["slope_signs"],
                  "delta_theta_z_sign": PAPER["delta_theta_z_sign"]},
    }
