"""Learning a commissioned screen's healthy motion from its own steady running.

:func:`calibrate` turns healthy windows into a
:class:`~monitor.diagnosis.calibration.Calibration`. Each window is scaled by its
projection onto the nominal healthy response, so the force scale keeps its
meaning; its material-mass factor is read from the size of its motion (an
eccentric exciter's force is its design force × (ω/ω_nominal)², and the box moves
as force over mass); the scaled shapes are regressed on load and speed; and where
the material sits is fitted to the load direction (:func:`fit_material`), since
how the motion's shape changes with load depends on the material's mass matrix
and on nothing of the springs' or the exciter's as-built errors.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .calibration import Calibration
from .estimator import DOF, MU_RANGE, ModelEstimator

__all__ = ["Window", "calibrate", "deviation", "material_matrix"]

MU_MARGIN = 0.05  # a fit's material-mass factor may leave the commissioning range by this (+ a quarter of it)
RIDGE = 1e-6  # relative ridge on the load and speed slopes
MIN_LOAD_SPAN = 0.03  # range of material-mass factor commissioning must see to locate the material


@dataclass(frozen=True)
class Window:
    """What commissioning keeps of one steady hop."""

    z: np.ndarray  # (6,) complex amplitudes, m and rad
    var: np.ndarray  # (6,) their noise variances
    omega: float  # rad/s, running speed
    group: str = ""  # the nominal model's best fault hypothesis for this window
    health: float = 1.0  # its health
    explained: float = 0.0  # the share of the nominal model's misfit that hypothesis explains


def deviation(est: ModelEstimator, cal: Calibration) -> float:
    """How far the as-built screen is from nominal: |H − G| / |G| at commissioning load and speed."""
    g = est.responses(0, 1.0, cal.mu_ref, cal.omega_ref)
    return float(np.linalg.norm(cal.h0 - g) / np.linalg.norm(g))


def material_factors(est: ModelEstimator, windows: Sequence[Window], inv: np.ndarray) -> np.ndarray:
    """Each window's material-mass factor μ, from the size of the motion.

    An eccentric exciter's force is its design force × (ω/ω_nominal)²; the box moves
    as force over total mass, so the amplitude at that force tells the mass (the
    model's healthy response at nominal load is the yardstick).
    """
    p = est.model.params
    out = []
    for w, iv in zip(windows, inv):
        g = est.responses(0, 1.0, 1.0, w.omega)
        c = np.sum(np.conj(g) * w.z * iv) / np.sum(np.abs(g) ** 2 * iv)
        total = (w.omega / p.omega_rad_s) ** 2 / abs(c) * p.total_mass_kg
        out.append((total - p.m_box_kg) / p.m_material_kg)
    return np.clip(np.array(out), *MU_RANGE)


def material_matrix(m_kg: float, r: np.ndarray, k2: np.ndarray) -> np.ndarray:
    """Mass matrix of material ``m_kg`` with centroid ``r`` (m) and radii of gyration² ``k2`` (m²)."""
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = m_kg * np.eye(3)
    out[:3, 3:], out[3:, :3] = -m_kg * skew, m_kg * skew
    out[3:, 3:] = m_kg * (np.diag(k2) + (r @ r) * np.eye(3) - np.outer(r, r))
    return out


def fit_material(est: ModelEstimator, h0: np.ndarray, v: np.ndarray, wt: np.ndarray, mu: float,
                 omega: float) -> np.ndarray:
    """Where the material sits, from how the motion's shape changes with load.

    The load direction v = dH/dμ is −D⁻¹ (∂D/∂μ) H: it depends on the material's mass
    matrix and on nothing of the springs' or the exciter's as-built errors. Fitted:
    the material's centroid (x, y) and its radii of gyration; returns its mass matrix
    per unit μ (the nominal one when the fit does not improve on it). θx and θy barely
    move on a healthy screen, so the material's own inertia about X and Y is not seen,
    and about Z it trades with the box's: only the centroid is fitted.
    """
    p, a, b = est.model.params, est._a, est._b
    g = est.responses(0, 1.0, 1.0, omega)
    sw = np.sqrt(wt)
    k_dyn = est._k_all * (1 + 1j * omega * b)

    k2_nom = np.diag(est._m_material)[3:] / p.m_material_kg

    def matrix(theta: np.ndarray) -> np.ndarray:
        return material_matrix(p.m_material_kg, np.array([theta[0], theta[1], 0.0]), k2_nom)

    def shape(theta: np.ndarray) -> np.ndarray:
        m_mat = matrix(theta)
        m = est._m0 + mu * m_mat
        d = k_dyn - omega**2 * m + 1j * omega * a * m
        vm = np.linalg.solve(d, (omega**2 - 1j * omega * a) * (m_mat @ h0))
        vm = vm - h0 * np.sum(np.conj(g) * vm * wt) / np.sum(np.conj(g) * h0 * wt)  # as the data are scaled
        e = sw * (v - vm)
        return np.concatenate([e.real, e.imag])

    start = np.zeros(2)
    lo, hi = np.r_[-p.d_x_m, -p.d_y_m], np.r_[p.d_x_m, 4 * p.d_y_m + 1.0]
    res = least_squares(shape, start, bounds=(lo, hi), x_scale=np.r_[0.1, 0.1])
    if not res.success or res.cost >= 0.5 * np.sum(shape(start) ** 2):
        return est._m_material.copy()
    return matrix(res.x)


def _wls(x: np.ndarray, y: np.ndarray, wt: np.ndarray) -> np.ndarray:
    """Per-channel weighted least squares: coefficients (k, 6) of y (n, 6) on x (n, k)."""
    coef = np.empty((x.shape[1], y.shape[1]), complex)
    for ch in range(y.shape[1]):
        sw = np.sqrt(wt[:, ch])
        a = x * sw[:, None]
        ata = a.T @ a
        coef[:, ch] = np.linalg.solve(ata + RIDGE * np.diag(np.r_[0.0, np.diag(ata)[1:]]), a.T @ (y[:, ch] * sw))
    return coef


def calibrate(est: ModelEstimator, windows: Sequence[Window]) -> tuple[Calibration, float]:
    """The healthy as-built response from healthy windows, and the median χ²/dof it leaves.

    Each window is scaled by its projection onto the nominal healthy response (so the
    force scale keeps its meaning) and its material-mass factor is read from the size
    of its motion; the shapes are regressed on load and speed, and the material's
    mass matrix is fitted to the load direction (:func:`fit_material`).
    """
    omega = np.array([w.omega for w in windows])
    om_ref = float(omega.mean())
    g_nom = est.responses(0, 1.0, 1.0, om_ref)
    inv = np.array([1.0 / np.maximum(w.var, 1e-300) for w in windows])
    c = np.array([np.sum(np.conj(g_nom) * w.z * iv) / np.sum(np.abs(g_nom) ** 2 * iv) for w, iv in zip(windows, inv)])
    s = np.array([w.z for w in windows]) / c[:, None]
    wt = inv * np.abs(c[:, None]) ** 2
    mu = material_factors(est, windows, inv)
    mu_ref = float(mu.mean())
    dw, dmu = omega / om_ref - 1.0, mu - mu_ref
    coef = _wls(np.stack([np.ones_like(dw), dmu, dw], axis=1), s, wt)
    if np.ptp(mu) >= MIN_LOAD_SPAN:
        m_mat = fit_material(est, coef[0], coef[1], wt.mean(axis=0), mu_ref, om_ref)
    else:  # too little load change to see where the material sits: the model's guess
        m_mat = est._m_material.copy()
        nominal = est.response(np.array([0]), om_ref)
        solved, g = nominal.evaluate(np.array([1.0]), np.array([mu_ref]))
        coef[1] = nominal.jacobian(solved, g)[0, :, 1]
    margin = 0.25 * float(np.ptp(mu)) + MU_MARGIN
    cal = Calibration(coef[0], coef[1], coef[2], om_ref, mu_ref, (float(mu.min()) - margin, float(mu.max()) + margin),
                      m_mat)
    chi = [est._refine(w.z, iv, [0], [1.0], [m], [False], w.omega, 10, cal)[0][0]
           for w, iv, m in zip(windows, inv, mu)]
    return cal, float(np.median(chi) / DOF)


