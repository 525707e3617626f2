"""``python -m monitor paper``: the reproduction as text tables (model | paper | error)."""

from __future__ import annotations

from typing import Any

from ..physics.paper import PAPER, SIDE_GROUP

__all__ = ["format_report"]


def _err(model: float, paper: float) -> str:
    return f"{100 * (model - paper) / paper:+.3f} %" if paper else "   n/a"


def format_report(r: dict[str, Any]) -> str:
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
