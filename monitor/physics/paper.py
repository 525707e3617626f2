"""The paper's published figures (:data:`PAPER`) and the model's time-domain Table 2.

Every paper number is here, labelled as the paper's; the model's numbers are
computed at run time (:func:`time_domain_table2` here, the rest in
:func:`monitor.diagnosis.reproduce.reproduce`, which needs the paper's Eq. 13).
"""

from __future__ import annotations

import math

import numpy as np

from typing import Any

from .model import ScreenModel
from .scenario import Scenario
from .simulator import simulate

__all__ = ["PAPER", "SIDE_GROUP", "sign", "time_domain_table2"]

# Figures printed in Cai et al. 2024 (Symmetry 16, 832): Table 2, Table 5, section 5.
PAPER: dict[str, Any] = {
    "table2": {"x_pp_m": 3.81e-3, "y_pp_m": 3.85e-3, "theta_z_pp_deg": 1.542e-2, "main_frequency_hz": 16.20},
    "table5_health": [1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2],
    "table5": {  # side: (x_pp ×1e-3 m, y_pp ×1e-3 m, z_pp ×1e-5 m) per health row
        "feed": ([3.8147, 3.8137, 3.8128, 3.8118, 3.8109, 3.8100, 3.8090, 3.8081, 3.8071],
                 [3.8487, 3.8467, 3.8446, 3.8425, 3.8404, 3.8382, 3.8359, 3.8336, 3.8313],
                 [0, 0.0047, 0.0087, 0.0120, 0.0148, 0.0170, 0.0183, 0.0191, 0.0193]),
        "discharge": ([3.8147, 3.8138, 3.8129, 3.8120, 3.8111, 3.8101, 3.8093, 3.8084, 3.8074],
                      [3.8487, 3.8473, 3.8457, 3.8442, 3.8426, 3.8410, 3.8394, 3.8377, 3.8360],
                      [0, 0.0036, 0.0074, 0.0114, 0.0155, 0.0198, 0.0243, 0.0290, 0.0385]),
    },
    # Tables 3 and 4: slope signs of the (θx, θz) and (θy, θz) ellipses' long axes
    "slope_signs": {"A": ("+", "-"), "B": ("-", "+"), "C": ("-", "+"), "D": ("+", "-")},
    "delta_theta_z_sign": {"feed": "-", "discharge": "+"},  # section 5 and Table 5 (NOTES.md)
    "validation": [("B", 0.65, 0.6612), ("C", 0.85, 0.8556)],  # section 5, Eq. 13 on ABAQUS data
}
SIDE_GROUP = {"feed": "B", "discharge": "C"}  # the group simulated for each side (A, D by symmetry)


def sign(v: float) -> str:
    """``+`` for a positive number, ``-`` otherwise."""
    return "+" if v > 0 else "-"


def time_domain_table2(model: ScreenModel, seconds: float = 20.0, fs: float = 1000.0) -> dict[str, float]:
    """As the paper did: Newmark-β from rest at full speed, pp and FFT peak over the last half."""
    sc = Scenario(duration_s=seconds, fs=fs, block=1000, noise_um=0.0, from_rest=True)
    q = np.concatenate([b.data for b in simulate(model, sc)], axis=1)[:, int(seconds * fs / 2):]
    pp = q.max(axis=1) - q.min(axis=1)
    x = q[0] - q[0].mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n=16 * x.size))
    k = int(np.argmax(spec))
    a, b, c = np.log(spec[k - 1 : k + 2])  # parabolic interpolation of the log peak
    peak = k + 0.5 * (a - c) / (a - 2 * b + c)
    return {"x_pp_m": float(pp[0]), "y_pp_m": float(pp[1]),
            "theta_z_pp_deg": math.degrees(pp[5]), "main_frequency_hz": peak * fs / (16 * x.size)}
