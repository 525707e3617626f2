"""Model-based diagnosis: fit the 6-DOF model to a window's complex amplitudes.

Measured: Z (6 complex amplitudes at the running frequency ω) and their noise
variances v (E|noise|²). Model: Z ≈ c·G(g, h, μ, ω), where G is the response
of the model with group g at health h and material-mass factor μ, and the
complex scale c (force magnitude and phase) is a nuisance solved in closed form.
Ratios of the six responses do not depend on force or phase; they depend on load
only weakly and through the model, so μ is fitted too.

χ²(G) = 2·(Σ|Z|²/v − |Σ Ḡ Z/v|² / Σ|G|²/v) for the best c. The fault hypothesis
minimises χ² over (g, h, μ) (a grid, then Nelder-Mead); the healthy one over μ at h = 1.
σ_h comes from the curvature of χ² (Δχ² = 1).

>>> import numpy as np
>>> from monitor.model import ScreenModel
>>> m = ScreenModel()
>>> z = 0.9 * np.exp(0.3j) * m.harmonic({"C": 0.6}, 1.1)
>>> e = ModelEstimator(m).fit(z, np.full(6, 1e-16), m.params.omega_rad_s)
>>> e.group, round(float(e.health), 3), round(float(e.mass_factor), 2), round(e.force_scale, 2)
('C', 0.6, 1.1, 0.9)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from .model import GROUPS, ScreenModel, group_stiffness

H_MIN = 0.05
MU_RANGE = (0.5, 1.6)


@dataclass
class Estimate:
    """Best single-group fault hypothesis against the healthy one, for one window."""

    group: str
    health: float
    health_sigma: float
    mass_factor: float
    force_scale: float  # |c|: exciting force relative to the screen's nominal
    chi2_fault: float
    chi2_healthy: float
    dof: int
    mass_factor_healthy: float = 1.0  # μ of the healthy hypothesis' fit

    @property
    def evidence(self) -> float:
        """Δχ² of the fault hypothesis over the healthy screen (≥ 0)."""
        return max(self.chi2_healthy - self.chi2_fault, 0.0)


class ModelEstimator:
    """Fits (group, health, mass) with force scale and phase as nuisance parameters."""

    def __init__(self, model: ScreenModel):
        self.model = model
        p = model.params
        self._k_groups = group_stiffness(p)
        self._k_all = self._k_groups.sum(axis=0)
        self._m0 = model.mass_matrix(0.0)
        self._m_material = model.mass_matrix(1.0) - self._m0
        self._rhs = -1j * model.force_vector()
        self._a, self._b = p.rayleigh_a, p.rayleigh_b

    def responses(self, group: int, h: np.ndarray, mu: np.ndarray, omega: float) -> np.ndarray:
        """G for arrays of health and mass factor (same shape S): (S..., 6) complex."""
        h, mu = np.broadcast_arrays(np.asarray(h, float), np.asarray(mu, float))
        k = self._k_all + (h[..., None, None] - 1.0) * self._k_groups[group]
        m = self._m0 + mu[..., None, None] * self._m_material
        d = k - omega**2 * m + 1j * omega * (self._a * m + self._b * k)
        return np.linalg.solve(d, np.broadcast_to(self._rhs, d.shape[:-1])[..., None])[..., 0]

    @staticmethod
    def chi2(z: np.ndarray, w: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """χ² and best complex scale c for each model response in ``g`` (..., 6); w = 1/v."""
        zz = np.sum(np.abs(z) ** 2 * w)
        gz = np.sum(np.conj(g) * z * w, axis=-1)
        gg = np.sum(np.abs(g) ** 2 * w, axis=-1)
        return 2.0 * (zz - np.abs(gz) ** 2 / gg), gz / gg

    def _refine(self, z, w, group, h, mu, omega, free_h=True, iterations=20):
        """Gauss-Newton on (h, μ, Re c, Im c) from a start point; returns (χ², h, μ, c, cov)."""
        sw = np.sqrt(2.0 * w)
        dd_h = (1 + 1j * omega * self._b) * self._k_groups[group]
        dd_mu = (-(omega**2) + 1j * omega * self._a) * self._m_material

        def evaluate(h, mu):
            k = self._k_all + (h - 1.0) * self._k_groups[group]
            m = self._m0 + mu * self._m_material
            d = k - omega**2 * m + 1j * omega * (self._a * m + self._b * k)
            g = np.linalg.solve(d, self._rhs)
            return d, g

        d, g = evaluate(h, mu)
        _, c = self.chi2(z, w, g)
        c = complex(c)
        chi = float(np.sum(np.abs(sw * (z - c * g)) ** 2))
        cov = np.full((4, 4), np.inf)
        for _ in range(iterations):
            dg = np.linalg.solve(d, -np.stack([dd_h @ g, dd_mu @ g], axis=1))  # dG/dh, dG/dμ
            cols = [c * dg[:, 0], c * dg[:, 1], g, 1j * g] if free_h else [c * dg[:, 1], g, 1j * g]
            jc = -sw[:, None] * np.stack(cols, axis=1)
            jac = np.concatenate([jc.real, jc.imag])
            e = sw * (z - c * g)
            res = np.concatenate([e.real, e.imag])
            jtj = jac.T @ jac
            try:
                step = np.linalg.solve(jtj, -jac.T @ res)
            except np.linalg.LinAlgError:
                break
            if not free_h:
                step = np.concatenate([[0.0], step])
            if abs(step[0]) < 1e-7 and abs(step[1]) < 1e-7:
                break  # converged
            for _ in range(6):  # step halving keeps χ² from rising and h, μ in bounds
                h1 = min(max(h + step[0], H_MIN), 1.0)
                mu1 = min(max(mu + step[1], MU_RANGE[0]), MU_RANGE[1])
                c1 = c + step[2] + 1j * step[3]
                d1, g1 = evaluate(h1, mu1)
                chi1 = float(np.sum(np.abs(sw * (z - c1 * g1)) ** 2))
                if chi1 <= chi + 1e-9:
                    break
                step = step / 2
            else:
                break
            h, mu, c, d, g, chi = h1, mu1, c1, d1, g1, chi1
        try:
            cov = np.linalg.inv(jtj)
        except np.linalg.LinAlgError:
            pass
        return chi, h, mu, c, cov

    def fit(self, z: np.ndarray, var: np.ndarray, omega: float, prior: Estimate | None = None) -> Estimate:
        """Fit one window: Z (6 complex), var (6, E|noise|²), ω (rad/s).

        ``prior``, the previous window's estimate, only sets the starting points.
        """
        w = 1.0 / np.maximum(var, 1e-300)
        mu0 = prior.mass_factor_healthy if prior else 1.0
        chi_h, _, mu_h, _, _ = self._refine(z, w, 0, 1.0, mu0, omega, free_h=False)
        hs = np.linspace(H_MIN, 1.0, 20)  # coarse: every group over health, one batched solve each
        coarse = np.array([self.chi2(z, w, self.responses(g, hs, mu_h, omega))[0] for g in range(4)])
        best = coarse.min(axis=1)
        order = np.argsort(best)
        # A/B (and C/D) differ only in phase: refine the runner-up too when it is close
        groups = order[:2] if best[order[1]] - best[order[0]] < max(25.0, 0.25 * best[order[0]]) else order[:1]
        fits = []
        for g in groups:
            if prior is not None and GROUPS[g] == prior.group:
                start = (prior.health, prior.mass_factor)
            else:
                start = (hs[int(np.argmin(coarse[g]))], mu_h)
            fits.append((int(g), *self._refine(z, w, int(g), *start, omega)))
        g, chi, h, mu, c, cov = min(fits, key=lambda f: f[1])
        sigma = float(np.sqrt(cov[0, 0])) if np.isfinite(cov[0, 0]) and cov[0, 0] > 0 else float("inf")
        return Estimate(GROUPS[g], h, sigma, mu, abs(c), chi, chi_h, dof=2 * 6 - 4, mass_factor_healthy=mu_h)
