"""The decision layer: unknown, healthy, or faulty at a group with a health.

``unknown`` when the window cannot be judged: not full yet, the screen is
starting, running down or stopped (frequency off nominal, amplitude changing,
phase not advancing as a steady or slowly wandering speed would, no force), or
no hypothesis explains the motion (more than ``max_misfit`` of it left over).
``healthy`` when no single-group loss is distinguishable from what the model
cannot explain anyway (the fault hypothesis improves χ², divided by the fit's
Birge ratio max(1, χ²/dof), by less than ``fault_evidence``; health 1.0), the
fit leaves at most ``max_healthy_misfit`` of the motion unexplained and a loss of
``healthy_rules_out`` in any group would have been called (its health's σ, times the
Birge ratio's root, at most ``healthy_rules_out`` / √``fault_evidence``), or when
the loss is shallower than ``min_fault_depth`` (health as fitted). Otherwise
``faulty`` at the group. Against the nominal model an as-built screen's own
asymmetry is a misfit of 1–5 %, and so is a sensor a few per cent off: a fault
at 65 % then hides in it (its evidence, divided by the Birge ratio, stays under
``fault_evidence``), so such a window is ``unknown`` (unexplained: what
commissioning learns from), not ``healthy``; only gross faults stand out before
commissioning. A window too noisy for a loss of ``healthy_rules_out`` to stand out
is ``unknown`` too (heavy noise had B at 70 % read healthy). After commissioning,
the misfit is the noise's and faults stand out early.

>>> s = DecisionSettings()
>>> s.fault_evidence
30.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import GROUPS, SIDE, Side, State
from ..dsp.window import WindowAmplitudes
from ..errors import ConfigError
from .estimator import Estimate

__all__ = ["DecisionSettings", "Decision", "decide", "steady_reason", "unknown"]

NO_MOTION_SNR = 100.0  # |Z|² over its noise variance: below on all six channels, nothing to fit
LOOSE_SCALE = 4.0  # a Birge ratio above: the fit's misfit at least twice the noise, the uncertainty its own


@dataclass(frozen=True)
class DecisionSettings:
    fault_evidence: float = 30.0  # Δχ² (fault vs healthy) needed to call a fault
    frequency_tolerance: float = 0.08  # relative to nominal; beyond: starting or running down
    max_amplitude_spread: float = 0.15  # (max − min)/mean of segment amplitudes in a window
    max_phase_rms: float = 0.3  # rad
    min_force_scale: float = 0.3  # relative to nominal: below, the exciter is off
    max_misfit: float = 0.1  # fraction of the motion no hypothesis explains: not a steady response
    max_healthy_misfit: float = 0.01  # healthy only if the fit leaves at most this unexplained (else a fault may hide)
    healthy_rules_out: float = 0.2  # healthy only if a loss this deep in any group would have been called
    min_fault_depth: float = 0.08  # a fault is called only at health ≤ 1 − this

    def __post_init__(self) -> None:
        ranges = {"fault_evidence": (0.0, 1e9), "frequency_tolerance": (1e-4, 0.5),
                  "max_amplitude_spread": (1e-4, 10.0), "max_phase_rms": (1e-4, 10.0),
                  "min_force_scale": (0.0, 1.0), "max_misfit": (1e-6, 1.0), "max_healthy_misfit": (1e-6, 1.0),
                  "healthy_rules_out": (1e-3, 1.0),
                  "min_fault_depth": (0.0, 0.5)}
        for name, (lo, hi) in ranges.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and lo <= v <= hi):  # NaN fails too
                raise ConfigError(f"[decision] {name} must be in {lo:g}..{hi:g}, got {v!r}")


@dataclass(frozen=True)
class Decision:
    state: State
    location: str | None
    side: Side | None
    health: float | None
    reason: str  # why unknown, or "" otherwise
    unexplained: bool = False  # unknown only because no hypothesis fits: steady, what commissioning learns


def unknown(reason: str) -> Decision:
    return Decision(State.UNKNOWN, None, None, None, reason)


def steady_reason(amp: WindowAmplitudes, nominal_hz: float, s: DecisionSettings) -> str:
    """Why the window is not steady running, or "" when it is."""
    if abs(amp.frequency_hz / nominal_hz - 1.0) > s.frequency_tolerance:
        return f"frequency {amp.frequency_hz:.2f} Hz is not running speed"
    if amp.amplitude_spread > s.max_amplitude_spread:
        return f"amplitude changing ({amp.amplitude_spread:.0%} in the window)"
    if amp.phase_rms > s.max_phase_rms:
        return "phase not steady"
    if not np.any(np.abs(amp.z) ** 2 > NO_MOTION_SNR * amp.var):
        return "no motion above the noise (flat or zero signals)"
    return ""


def decide(est: Estimate, s: DecisionSettings, group: str | None = None) -> Decision:
    """Healthy or faulty from a steady window's model fit.

    ``group`` is the location chosen from several windows (their χ² summed); by
    default the window's own best group.
    """
    group = group or est.group
    fit = est.groups[GROUPS.index(group)]
    if est.force_scale < s.min_force_scale:
        return unknown("exciter force too low: stopped or starting")
    if est.misfit > s.max_misfit:
        return Decision(State.UNKNOWN, None, None, None, f"motion does not fit the model ({est.misfit:.0%} unexplained)",
                        unexplained=True)
    # the evidence counts against what the model cannot explain anyway (Birge ratio, ≥ 1), and a
    # fault must be deep enough to matter: as-built asymmetry is not a fault
    if (est.chi2_healthy - fit.chi2) / est.scale < s.fault_evidence:
        if est.misfit > s.max_healthy_misfit:  # a fault could hide in what the model leaves unexplained
            return Decision(State.UNKNOWN, None, None, None, f"motion fits the model too loosely to rule out a fault "
                            f"({est.misfit:.1%} unexplained: commission the screen, or check its sensors)",
                            unexplained=True)
        sigma = max(g.sigma for g in est.groups) * math.sqrt(est.scale)  # NaN fails the test below too
        if not sigma * math.sqrt(s.fault_evidence) <= s.healthy_rules_out:  # such a loss would not stand out
            why = "too noisy" if est.scale <= LOOSE_SCALE else (  # else σ is the misfit's, not the noise's
                f"the model fits the motion too loosely (a misfit {math.sqrt(est.scale):.0f}x the noise: a load far "
                "from the drawing's, such as running empty or overloaded, or sensors off)")
            return Decision(State.UNKNOWN, None, None, None, f"{why} to rule out a fault (health ±{sigma:.1%}: "
                            f"a loss of {s.healthy_rules_out:.0%} would not stand out)", unexplained=True)
        return Decision(State.HEALTHY, None, None, 1.0, "")  # no loss distinguishable from noise
    if fit.health > 1.0 - s.min_fault_depth:
        return Decision(State.HEALTHY, None, None, fit.health, "")  # a loss, too shallow to matter
    return Decision(State.FAULTY, group, SIDE[group], fit.health, "")
