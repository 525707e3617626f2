"""``python -m monitor paper``: the model beside the paper's published figures.

Every model number is computed here at run time; every paper number is in
:data:`PAPER` and labelled as the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from .model import GROUPS, SIDE, ScreenModel, ellipse_slope, peak_to_peak
from .paper_method import eq13
from .scenario import Scenario
from .simulator import simulate

# Figures printed in Cai et al. 2024 (Symmetry 16, 832): Table 2, Table 5, section 5.
PAPER = {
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


def _sign(v: float) -> str:
    return "+" if v > 0 else "-"


def time_domain_table2(model: ScreenModel, seconds: float = 20.0, fs: float = 1000.0) -> dict:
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


def reproduce(model: ScreenModel | None = None) -> dict:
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
            signs.add((_sign(ellipse_slope(y[5], y[3])), _sign(ellipse_slope(y[5], y[4]))))
        consistent &= len(signs) == 1
        sx, sy = signs.pop()
        slopes[g] = {"theta_x_theta_z": sx, "theta_y_theta_z": sy}
    dz = {side: _sign(abs(model.harmonic({g: 0.65})[5]) - abs(y0[5])) for side, g in SIDE_GROUP.items()}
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


def _err(model: float, paper: float) -> str:
    return f"{100 * (model - paper) / paper:+.3f} %" if paper else "   n/a"


def format_report(r: dict) -> str:
    """The reproduction as text tables (model | paper | error)."""
    lines = [f"Screen model (Table 1 parameters); delta calibrated to theta_z_pp: {r['table2']['delta_m']:.5f} m",
             "", "Table 2, healthy steady state (Newmark-beta, 20 s from rest, last 10 s)",
             f"  {'':26}{'model':>12}{'paper':>12}{'error':>11}"]
    p2 = PAPER["table2"]
    for k, label, scale in (("x_pp_m", "x_pp (mm)", 1e3), ("y_pp_m", "y_pp (mm)", 1e3),
                            ("theta_z_pp_deg", "theta_z_pp (1e-2 deg)", 1e2),
                            ("main_frequency_hz", "main frequency (Hz)", 1.0)):
        v = r["table2"][k]
        lines.append(f"  {label:26}{v * scale:12.4f}{p2[k] * scale:12.4f}{_err(v, p2[k]):>11}")
    h = r["table2_harmonic"]
    lines.append(f"  harmonic solution: x_pp {h['x_pp_m'] * 1e3:.4f} mm, y_pp {h['y_pp_m'] * 1e3:.4f} mm, "
                 f"drive {h['main_frequency_hz']:.3f} Hz (the paper's 16.20 Hz is its FFT bin)")
    lines += ["", "Table 5, peak-to-peak vs health of one group (model | paper | error)"]
    for side in ("feed", "discharge"):
        px, py, pz = PAPER["table5"][side]
        lines.append(f"  {side} side (group {SIDE_GROUP[side]}):  health   x_pp mm (paper, err)"
                     f"          y_pp mm (paper, err)          z_pp 1e-5 m (paper)")
        rows = [row for row in r["table5"] if row["side"] == side]
        for i, row in enumerate(rows):
            lines.append(f"  {'':24}{row['health']:5.1f}  {row['x_pp_m'] * 1e3:.4f} ({px[i]:.4f}, "
                         f"{_err(row['x_pp_m'] * 1e3, px[i])})  {row['y_pp_m'] * 1e3:.4f} ({py[i]:.4f}, "
                         f"{_err(row['y_pp_m'] * 1e3, py[i])})  {row['z_pp_m'] * 1e5:.4f} ({pz[i]:.4f})")
    lines += ["  z_pp cannot match: the paper's z column comes from its printed K, whose terms imply",
              "  inconsistent spring positions (NOTES.md, erratum 2 and 5); a geometry-built K gives these.",
              "", "Tables 3 and 4, long-axis slope signs (theta_x-theta_z, theta_y-theta_z): model | paper"]
    for g, s in r["slope_signs"].items():
        ps = PAPER["slope_signs"][g]
        ok = (s["theta_x_theta_z"], s["theta_y_theta_z"]) == ps
        lines.append(f"  K{g}: ({s['theta_x_theta_z']}, {s['theta_y_theta_z']}) | ({ps[0]}, {ps[1]})"
                     f"  {'same' if ok else 'DIFFERENT'}")
    lines.append("  (the same signs at health 0.9, 0.65 and 0.2: "
                 f"{'yes' if r['slope_signs_same_for_all_health'] else 'NO'})")
    lines += ["", "Sign of delta theta_z_pp (fault 65 % minus healthy): model | paper"]
    for side, s in r["delta_theta_z_sign"].items():
        lines.append(f"  {side:10} {s} | {PAPER['delta_theta_z_sign'][side]}")
    lines += ["", "Eq. 13 on the model's responses (section 5 validation): model | paper"]
    for v in r["validation"]:
        lines.append(f"  K{v['group']} at {v['health']:.0%}: {v['estimated']:.2%} | {v['paper_estimated']:.2%}")
    lines += ["", "Natural frequencies (Hz): " + ", ".join(f"{f:.3f}" for f in r["natural_frequencies_hz"])]
    return "\n".join(lines)
