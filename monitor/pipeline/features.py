"""Feature building: one hop's window amplitudes and diagnosis as a :class:`~monitor.records.Features`.

Besides the model-based estimate, the paper's quantities: peak-to-peaks, Δθz_pp
against the baseline, the long-axis slopes of the (θx, θz) and (θy, θz)
ellipses, and the paper's location and Eq. 13 health (judged windows only).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..constants import CHANNELS, GROUPS, State
from ..diagnosis.baseline import Baseline
from ..diagnosis.paper_method import eq13, locate
from ..dsp.window import WindowAmplitudes
from ..physics.model import ellipse_slope
from ..records import Features
from .diagnoser import Diagnosis

__all__ = ["build_features", "blind_features", "finite_or_none"]


def finite_or_none(v: float | None) -> float | None:
    """A JSON-safe number: None for missing or non-finite (no Infinity in the payloads)."""
    return None if v is None or not math.isfinite(v) else float(v)


def build_features(screen_id: str, time: float, amp: WindowAmplitudes, diag: Diagnosis,
                   baseline: Baseline, commissioning: str = "", sensors: Mapping[str, str] | None = None,
                   disagreement: Mapping[str, float] | None = None) -> Features:
    """The feature object of one hop ending at ``time`` (UNIX s).

    σ_h and the evidence are scaled by the fit's Birge ratio, so a fit that the model
    explains only to its own limits (an uncommissioned as-built screen) claims no more
    than it knows.
    """
    z, dec, est, best, opt = amp.z, diag.decision, diag.estimate, diag.best, finite_or_none
    scale = est.scale if est else 1.0
    if baseline.calibration is not None:
        deviation = baseline.deviation
    else:  # the nominal model's own misfit is how far this screen is from it
        deviation = est.misfit if est else None
    pp = 2 * np.abs(z)
    slope_x, slope_y = ellipse_slope(z[5], z[3]), ellipse_slope(z[5], z[4])
    d_tz = float(pp[5] - baseline.theta_z_pp)
    loc_p = health_p = None
    if dec.state != State.UNKNOWN:
        loc_p, side_p = locate(d_tz, slope_x)
        health_p = min(max(eq13(pp[0], pp[1], pp[2], side_p), 0.0), 1.0)
    return Features(
        screen_id=screen_id, time=time, state=dec.state, reason=dec.reason,
        frequency_hz=amp.frequency_hz, pp={c: float(v) for c, v in zip(CHANNELS, pp)},
        phasor={c: [float(v.real), float(v.imag)] for c, v in zip(CHANNELS, z)},
        delta_theta_z_pp=d_tz, slope_theta_x_theta_z=slope_x, slope_theta_y_theta_z=slope_y,
        location=dec.location, side=dec.side, health=opt(dec.health),
        health_sigma=opt(best.sigma * math.sqrt(scale) if best and dec.state == State.FAULTY else None),
        health_paper=opt(health_p), location_paper=loc_p,
        mass_factor=opt(best.mass_factor if best else None),
        mass_factor_sigma=opt(best.mass_sigma if best else None),
        force_scale=opt(best.force_scale if best else None),
        force_scale_sigma=opt(best.force_sigma if best else None),
        evidence=opt(est.evidence / scale if est else None), location_margin=opt(diag.margin),
        noise_rms={c: float(v) for c, v in zip(CHANNELS, np.sqrt(amp.var * amp.samples / 4))},
        baseline=baseline.source, as_built_deviation=opt(deviation), misfit=opt(est.misfit if est else None),
        commissioning=commissioning, sensors=dict(sensors or {}), sensor_disagreement=_ratios(disagreement),
        group_health={} if est is None else {g: float(f.health) for g, f in zip(GROUPS, est.groups)
                                             if math.isfinite(f.health)})


def _ratios(disagreement: Mapping[str, float] | None) -> dict[str, float]:
    return {k: round(v, 4) for k, v in (disagreement or {}).items() if math.isfinite(v)}


def blind_features(screen_id: str, time: float, reason: str, baseline: Baseline, sensors: Mapping[str, str],
                   disagreement: Mapping[str, float]) -> Features:
    """An ``unknown`` hop of an accelerometer screen whose good sensors cannot observe the six motions."""
    return Features(
        screen_id=screen_id, time=time, state=State.UNKNOWN, reason=reason, frequency_hz=None, pp={}, phasor={},
        delta_theta_z_pp=None, slope_theta_x_theta_z=None, slope_theta_y_theta_z=None, location=None, side=None,
        health=None, health_sigma=None, health_paper=None, location_paper=None, mass_factor=None,
        mass_factor_sigma=None, force_scale=None, force_scale_sigma=None, evidence=None, location_margin=None,
        noise_rms={}, baseline=baseline.source, sensors=dict(sensors), sensor_disagreement=_ratios(disagreement))
