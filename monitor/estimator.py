"""Model-based diagnosis: fit the 6-DOF model to a window's complex amplitudes.

Measured: Z (6 complex amplitudes at the running frequency ω) and their noise
variances v (E|noise|²). Model: Z ≈ c·G(g, h, μ, ω), where G is the response
of the model with group g at health h and material-mass factor μ, and the
complex scale c (force magnitude and phase) is a nuisance solved in closed form.
Ratios of the six responses do not depend on force or phase; they depend on load
only weakly and through the model, so μ is fitted too.

χ²(G) = 2·(Σ|Z|²/v − |Σ Ḡ Z/v|² / Σ|G|²/v) for the best c. Each group's fault
hypothesis minimises χ² over (h, μ, c), the healthy one over (μ, c) at h = 1, all five
at once by batched Gauss-Newton with step halving (a grid gives the first start; later
windows start from the previous fit). σ_h comes from the curvature of χ² (Δχ² = 1).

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

from .model import GROUPS, ScreenModel, group_stiffness

H_MIN = 0.05
MU_RANGE = (0.5, 1.6)


@dataclass(frozen=True)
class GroupFit:
    """The best fit of one group's fault hypothesis."""

    chi2: float
    health: float
    mass_factor: float
    sigma: float  # of the health
    force_scale: float
    mass_sigma: float = float("inf")
    force_sigma: float = float("inf")


DOF = 2 * 6 - 4  # degrees of freedom of a fit: 12 real residuals, 4 parameters


@dataclass
class Estimate:
    """Every group's fault hypothesis against the healthy one, for one window."""

    groups: list[GroupFit]  # per group A..D
    chi2_healthy: float
    mass_factor_healthy: float  # μ of the healthy hypothesis' fit

    @property
    def best(self) -> GroupFit:
        """The fit of the group this window alone favours."""
        return min(self.groups, key=lambda f: f.chi2)

    @property
    def group(self) -> str:
        return GROUPS[self.groups.index(self.best)]

    @property
    def health(self) -> float:
        return self.best.health

    @property
    def health_sigma(self) -> float:
        return self.best.sigma

    @property
    def mass_factor(self) -> float:
        return self.best.mass_factor

    @property
    def force_scale(self) -> float:
        """|c|: exciting force relative to the screen's nominal."""
        return self.best.force_scale

    @property
    def chi2_fault(self) -> float:
        return self.best.chi2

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

    def _refine(self, z, w, groups, h, mu, free_h, omega, iterations):
        """Gauss-Newton on (h, μ, Re c, Im c) for several hypotheses at once (batched solves).

        ``groups``, ``h``, ``mu``, ``free_h``: one entry per hypothesis; a hypothesis with
        ``free_h`` False keeps h fixed (the healthy screen, h = 1). Returns arrays of χ², h,
        μ, c and the parameter covariances (n, 4, 4).
        """
        groups = np.asarray(groups)
        h, mu = np.array(h, float), np.array(mu, float)
        free = np.asarray(free_h, bool)
        sw = np.sqrt(2.0 * w)
        # D(h, μ) = d0 + h·dd_h + μ·dd_mu: dynamic stiffness, linear in both
        dd_h = (1 + 1j * omega * self._b) * self._k_groups[groups]
        dd_mu = (-(omega**2) + 1j * omega * self._a) * self._m_material
        k0 = self._k_all - self._k_groups[groups]
        d0 = k0 - omega**2 * self._m0 + 1j * omega * (self._a * self._m0 + self._b * k0)
        rhs = np.broadcast_to(self._rhs, (len(groups), 6))[..., None]

        def evaluate(h, mu):
            d = d0 + h[:, None, None] * dd_h + mu[:, None, None] * dd_mu
            return d, np.linalg.solve(d, rhs)[..., 0]

        lo, hi = np.array([H_MIN, MU_RANGE[0]]), np.array([1.0, MU_RANGE[1]])
        d, g = evaluate(h, mu)
        _, c = self.chi2(z, w, g)
        chi = np.sum(np.abs(sw * (z - c[:, None] * g)) ** 2, axis=1)
        jtj = np.tile(np.eye(4), (len(groups), 1, 1))
        done = np.zeros(len(groups), bool)  # converged, or no step improves χ²
        for _ in range(iterations):
            cols = np.empty((len(groups), 6, 4), complex)
            cols[..., :2] = c[:, None, None] * np.linalg.solve(  # dG/dh, dG/dμ = −D⁻¹ (∂D) G
                d, -np.stack([(dd_h @ g[..., None])[..., 0], g @ dd_mu.T], axis=-1))
            cols[..., 2], cols[..., 3] = g, 1j * g
            cols[~free, :, 0] = 0.0
            jc = cols * -sw[None, :, None]
            jac = np.concatenate([jc.real, jc.imag], axis=1)  # (n, 12, 4)
            e = sw * (z - c[:, None] * g)
            res = np.concatenate([e.real, e.imag], axis=1)
            jt = jac.transpose(0, 2, 1)
            jtj = jt @ jac
            jtj[~free, 0, 0] = 1.0
            step = np.linalg.solve(jtj, -(jt @ res[..., None]))[..., 0]
            # a parameter held at a bound by a step pushing outward stays there
            x = np.stack([h, mu], axis=1)
            step[:, :2] *= ~(((x >= hi) & (step[:, :2] > 0)) | ((x <= lo) & (step[:, :2] < 0)))
            done |= np.all(np.abs(step[:, :2]) < 1e-5, axis=1)
            if done.all():
                break  # converged (health is reported to 1e-4)
            step[done] = 0.0
            improved = np.zeros(len(groups), bool)
            for _ in range(6):  # step halving: χ² never rises, h and μ stay in bounds
                x1 = np.minimum(np.maximum(x + step[:, :2], lo), hi)
                c1 = c + step[:, 2] + 1j * step[:, 3]
                d1, g1 = evaluate(x1[:, 0], x1[:, 1])
                chi1 = np.sum(np.abs(sw * (z - c1[:, None] * g1)) ** 2, axis=1)
                ok = chi1 <= chi + 1e-9
                improved |= ok
                if ok.all():
                    h, mu, c, chi, d, g = x1[:, 0], x1[:, 1], c1, chi1, d1, g1
                    break
                h, mu = np.where(ok, x1[:, 0], h), np.where(ok, x1[:, 1], mu)
                c, chi = np.where(ok, c1, c), np.where(ok, chi1, chi)
                d, g = np.where(ok[:, None, None], d1, d), np.where(ok[:, None], g1, g)
                x = np.stack([h, mu], axis=1)
                step[ok] = 0.0
                step = step / 2
            done |= ~improved
        try:
            cov = np.linalg.inv(jtj)
        except np.linalg.LinAlgError:
            cov = np.full_like(jtj, np.inf)
        return chi, h, mu, c, cov

    def fit(self, z: np.ndarray, var: np.ndarray, omega: float, prior: Estimate | None = None) -> Estimate:
        """Fit one window: Z (6 complex), var (6, E|noise|²), ω (rad/s).

        Every group is fitted (its χ² is kept in ``Estimate.groups``): A and D, or B and
        C, differ mainly in θz, which load also moves, so a pair can be close in one
        window and is told apart by accumulating windows. ``prior``, the previous
        window's estimate, only sets the starting points.
        """
        w = 1.0 / np.maximum(var, 1e-300)
        if prior is None:  # coarse start: healthy μ, then every group over health in one batched solve
            _, _, mu_h, _, _ = self._refine(z, w, [0], [1.0], [1.0], [False], omega, 20)
            hs = np.linspace(H_MIN, 1.0, 20)
            starts = [(float(hs[int(np.argmin(self.chi2(z, w, self.responses(g, hs, mu_h[0], omega))[0]))]),
                      float(mu_h[0])) for g in range(4)]
            mu_start_h, iterations = float(mu_h[0]), 20
        else:  # the previous, overlapping window's fit: a few steps suffice to track it
            starts = [(f.health, f.mass_factor) for f in prior.groups]
            mu_start_h, iterations = prior.mass_factor_healthy, 1
        hyp = [0, 0, 1, 2, 3]  # the healthy screen, then a fault in each group
        chi, h, mu, c, cov = self._refine(
            z, w, hyp, [1.0] + [s[0] for s in starts], [mu_start_h] + [s[1] for s in starts],
            [False, True, True, True, True], omega, iterations)
        def sd(v):
            return np.where(np.isfinite(v) & (v > 0), np.sqrt(np.abs(v)), np.inf)

        u = np.stack([c.real, c.imag], axis=1) / np.abs(c)[:, None]  # d|c| / d(Re c, Im c)
        var_c = np.einsum("ni,nij,nj->n", u, cov[:, 2:, 2:], u)
        sig_h, sig_mu, sig_c = sd(cov[:, 0, 0]), sd(cov[:, 1, 1]), sd(var_c)
        fits = [GroupFit(float(chi[i]), float(h[i]), float(mu[i]), float(sig_h[i]), float(abs(c[i])),
                         float(sig_mu[i]), float(sig_c[i])) for i in range(1, 5)]
        return Estimate(fits, float(chi[0]), float(mu[0]))
