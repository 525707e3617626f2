"""The decision layer: unknown, healthy, or faulty at a group with a health.

``unknown`` when the window cannot be judged: not full yet, the screen is
starting, running down or stopped (frequency off nominal, amplitude changing,
phase not advancing linearly, no force), or the model cannot describe the
motion at all. ``healthy`` when no single-group loss is distinguishable from
noise (the fault hypothesis improves χ² by less than ``fault_evidence``).
Otherwise ``faulty`` at the fitted group.

>>> s = DecisionSettings()
>>> s.fault_evidence
30.0
"""

from __future__ import annotations

from dataclasses import dataclass

from ..constants import GROUPS, SIDE, Side, State
from ..dsp.window import WindowAmplitudes
from .estimator import DOF, Estimate

__all__ = ["DecisionSettings", "Decision", "decide", "steady_reason", "unknown"]


@dataclass(frozen=True)
class DecisionSettings:
    fault_evidence: float = 30.0  # Δχ² (fault vs healthy) needed to call a fault
    frequency_tolerance: float = 0.08  # relative to nominal; beyond: starting or running down
    max_amplitude_spread: float = 0.15  # (max − min)/mean of segment amplitudes in a window
    max_phase_rms: float = 0.3  # rad
    min_force_scale: float = 0.3  # relative to nominal: below, the exciter is off
    max_chi2_per_dof: float = 1e4  # the motion is not a steady harmonic response at all


@dataclass(frozen=True)
class Decision:
    state: State
    location: str | None
    side: Side | None
    health: float | None
    reason: str  # why unknown, or "" otherwise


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
    if est.chi2_fault / DOF > s.max_chi2_per_dof:
        return unknown("motion does not fit the model (transient?)")
    if est.chi2_healthy - fit.chi2 < s.fault_evidence or fit.health >= 1.0:
        return Decision(State.HEALTHY, None, None, est.health, "")
    return Decision(State.FAULTY, group, SIDE[group], fit.health, "")
