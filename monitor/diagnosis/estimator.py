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
With a :class:`~monitor.diagnosis.calibration.Calibration` (a commissioned screen)
the responses are the screen's own learned healthy motion, faults carried through
the model (:class:`~monitor.diagnosis.calibration.Transferred`).

>>> import numpy as np
>>> from monitor.physics.model import ScreenModel
>>> m = ScreenModel()
>>> z = 0.9 * np.exp(0.3j) * m.harmonic({"C": 0.6}, 1.1)
>>> e = ModelEstimator(m).fit(z, np.full(6, 1e-16), m.params.omega_rad_s)
>>> e.group, round(float(e.health), 3), round(float(e.mass_factor), 2), round(e.force_scale, 2)
('C', 0.6, 1.1, 0.9)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..physics.model import ScreenModel, dynamic_stiffness, group_stiffness
from .calibration import Calibration, Transferred
from .estimate import DOF, Estimate, FitRequest, GroupFit
from .gauss_newton import H_MIN, MU_RANGE, GaussNewton, Linearised, Response, chi2_best_scale
from .whitened import Whitened, whitener

__all__ = ["ModelEstimator", "Estimate", "GroupFit", "FitRequest", "DOF", "H_MIN", "MU_RANGE"]

# χ², h, μ, c per hypothesis and their (n, 4, 4) parameter covariances
Refined = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
HYPOTHESES = np.array([0, 0, 1, 2, 3])  # the healthy screen, then a fault in each group
FREE = np.array([False, True, True, True, True])  # health fitted (the healthy screen's is 1)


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

    def responses(self, group: int, h: np.ndarray | float, mu: np.ndarray | float, omega: float,
                  cal: Calibration | None = None) -> np.ndarray:
        """G for arrays of health and mass factor (same shape S): (S..., 6) complex."""
        h, mu = np.broadcast_arrays(np.asarray(h, float), np.asarray(mu, float))
        if cal is not None:
            flat_h, flat_mu = h.ravel(), mu.ravel()
            resp = self.response(np.full(flat_h.size, group), omega, cal)
            return resp.evaluate(flat_h, flat_mu)[1].reshape(h.shape + (6,))
        k = self._k_all + (h[..., None, None] - 1.0) * self._k_groups[group]
        m = self._m0 + mu[..., None, None] * self._m_material
        d = dynamic_stiffness(k, m, omega, self._a, self._b)
        return np.linalg.solve(d, np.broadcast_to(self._rhs, d.shape[:-1])[..., None])[..., 0]

    chi2 = staticmethod(chi2_best_scale)

    def _refine(self, z: np.ndarray, w: np.ndarray, groups: Sequence[int] | np.ndarray, h: Sequence[float],
                mu: Sequence[float], free_h: Sequence[bool] | np.ndarray, omega: float, iterations: int,
                cal: Calibration | None = None, white: np.ndarray | None = None) -> Refined:
        """Gauss-Newton on (h, μ, Re c, Im c) for several hypotheses at once (batched solves).

        ``groups``, ``h``, ``mu``, ``free_h``: one entry per hypothesis; a hypothesis with
        ``free_h`` False keeps h fixed (the healthy screen, h = 1). Returns arrays of χ², h,
        μ, c and the parameter covariances (n, 4, 4). ``white``: ``z`` is whitened by it (the model is too).
        """
        rows = (len(groups), 6)
        resp = self.response(np.asarray(groups), omega, cal)
        return _iterate(GaussNewton(resp if white is None else Whitened(resp, white), np.broadcast_to(z, rows),
                                    np.broadcast_to(w, rows), np.array(h, float), np.array(mu, float),
                                    np.asarray(free_h, bool), MU_RANGE if cal is None else cal.mu_range), iterations)

    def fit_many(self, requests: Sequence[FitRequest]) -> list[Estimate | None]:
        """:meth:`fit` of each request (None: the fit failed, ``LinAlgError``), the same numbers. The windows
        of nominal screens that have a previous fit (the common case: one step each) iterate together."""
        out: list[Estimate | None] = [None] * len(requests)
        together = [i for i, r in enumerate(requests) if r.prior is not None and r.cal is None and r.cov is None]
        if len(together) > 1:
            try:
                for i, est in zip(together, self._tracked([requests[i] for i in together])):
                    out[i] = est
            except np.linalg.LinAlgError:  # one window's: each on its own, as fit would
                pass
        for i, r in enumerate(requests):
            if out[i] is None:
                try:
                    out[i] = self.fit(r.z, r.var, r.omega, r.prior, r.cal, r.cov)
                except np.linalg.LinAlgError:
                    pass
        return out

    def _tracked(self, requests: Sequence[FitRequest]) -> list[Estimate]:
        """Nominal windows with a previous fit, all five hypotheses of each in one iterate."""
        parts, z, w, h, mu = [], [], [], [], []
        for r in requests:
            wr = 1.0 / np.maximum(r.var, 1e-300)
            starts, mu_h, _ = self._starts(r.z, wr, r.omega, r.prior, None)
            parts.append(self._linearise(HYPOTHESES, r.omega))
            z.append(np.broadcast_to(r.z, (5, 6)))
            w.append(np.broadcast_to(wr, (5, 6)))
            h += [1.0] + [s[0] for s in starts]
            mu += [mu_h] + [s[1] for s in starts]
        chi, hh, mm, c, cov = _iterate(GaussNewton(Linearised.concat(parts), np.concatenate(z), np.concatenate(w),
                                                   np.array(h), np.array(mu), np.tile(FREE, len(requests))), 1, 5)
        return [_estimate(chi[k:k + 5], hh[k:k + 5], mm[k:k + 5], c[k:k + 5], cov[k:k + 5],
                          float(2.0 * np.sum(np.abs(r.z) ** 2 * w[i][0])))
                for i, (r, k) in enumerate(zip(requests, range(0, 5 * len(requests), 5)))]

    def response(self, groups: np.ndarray, omega: float, cal: Calibration | None = None) -> Response:
        """The model's response for hypotheses ``groups`` (a fault's group; 0 for the healthy one)."""
        if cal is None:
            return self._linearise(groups, omega)
        m_material = self._m_material if cal.m_material is None else cal.m_material
        return Transferred(self._linearise(groups, omega, m_material), cal, omega)

    def _linearise(self, groups: np.ndarray, omega: float, m_material: np.ndarray | None = None) -> Linearised:
        """D(h, μ) = d0 + h·dd_h + μ·dd_mu: the dynamic stiffness, linear in both."""
        m_mat = self._m_material if m_material is None else m_material
        dd_h = (1 + 1j * omega * self._b) * self._k_groups[groups]
        dd_mu = (-(omega**2) + 1j * omega * self._a) * m_mat
        k0 = self._k_all - self._k_groups[groups]
        d0 = dynamic_stiffness(k0, self._m0, omega, self._a, self._b)
        rhs = np.broadcast_to(self._rhs, (len(groups), 6))[..., None]
        return Linearised(d0, dd_h, np.repeat(dd_mu[None], len(groups), axis=0), rhs)

    def fit(self, z: np.ndarray, var: np.ndarray, omega: float, prior: Estimate | None = None,
            cal: Calibration | None = None, cov: np.ndarray | None = None) -> Estimate:
        """Fit one window: Z (6 complex), var (6, E|noise|²), ω (rad/s); ``cov`` (6, 6): errors correlated
        across the channels besides (an accelerometer layout's sensitivity tolerance), fitted by generalised
        least squares (:mod:`~monitor.diagnosis.whitened`).

        Every group is fitted (its χ² is kept in ``Estimate.groups``): A and D, or B and
        C, differ mainly in θz, which load also moves, so a pair can be close in one
        window and is told apart by accumulating windows. ``prior``, the previous
        window's estimate, only sets the starting points. ``cal``: the screen's
        commissioning (None: the nominal model).
        """
        white = None if cov is None else whitener(var, cov)
        z, w = (z, 1.0 / np.maximum(var, 1e-300)) if white is None else (white @ z, np.ones(6))
        starts, mu_start_h, iterations = self._starts(z, w, omega, prior, cal, white)
        chi, h, mu, c, pcov = self._refine(
            z, w, HYPOTHESES, [1.0] + [s[0] for s in starts], [mu_start_h] + [s[1] for s in starts],
            FREE, omega, iterations, cal, white)
        return _estimate(chi, h, mu, c, pcov, float(2.0 * np.sum(np.abs(z) ** 2 * w)))

    def _starts(self, z: np.ndarray, w: np.ndarray, omega: float, prior: Estimate | None, cal: Calibration | None,
                white: np.ndarray | None = None) -> tuple[list[tuple[float, float]], float, int]:
        """Starting (h, μ) per group, the healthy hypothesis' μ and the iteration budget (``white``: as
        :meth:`_refine`)."""
        if prior is None:  # coarse start: healthy μ, then every group over health in one batched solve
            mu0 = 1.0 if cal is None else cal.mu_ref
            _, _, mu_h, _, _ = self._refine(z, w, [0], [1.0], [mu0], [False], omega, 20, cal, white)
            hs = np.linspace(H_MIN, 1.0, 20)
            seen = [self.responses(g, hs, mu_h[0], omega, cal) for g in range(4)]
            if white is not None:
                seen = [g @ white.T for g in seen]
            starts = [(float(hs[int(np.argmin(self.chi2(z, w, g)[0]))]), float(mu_h[0])) for g in seen]
            return starts, float(mu_h[0]), 20
        # the previous, overlapping window's fit: a few steps suffice to track it
        return [(f.health, f.mass_factor) for f in prior.groups], prior.mass_factor_healthy, 1


def _iterate(gn: GaussNewton, iterations: int, per: int | None = None) -> Refined:
    """At most ``iterations`` steps; χ², h, μ, c and the covariances of each window's ``per`` rows (None: all
    rows are one window's)."""
    for _ in range(iterations):
        step = gn.step()
        if step is None:
            break  # converged (health is reported to 1e-4)
        gn.line_search(step)
    return gn.chi, gn.h, gn.mu, gn.c, _covariances(gn.jtj, per or len(gn.jtj))


def _covariances(jtj: np.ndarray, per: int) -> np.ndarray:
    """The inverse of each row's curvature; inf for all ``per`` rows of a window where one is singular, so that
    a window's covariances do not depend on the windows fitted with it.

    >>> jtj = np.tile(np.eye(4), (4, 1, 1)); jtj[3] = 0.0
    >>> cov = _covariances(jtj, 2); bool(np.isinf(cov[2:]).all()), bool((cov[:2] == np.eye(4)).all())
    (True, True)
    """
    try:
        return np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        cov = np.empty_like(jtj)
        for k in range(0, len(jtj), per):
            try:
                cov[k:k + per] = np.linalg.inv(jtj[k:k + per])
            except np.linalg.LinAlgError:
                cov[k:k + per] = np.inf
        return cov


def _sd(v: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(v) & (v > 0), np.sqrt(np.abs(v)), np.inf)


def _estimate(chi: np.ndarray, h: np.ndarray, mu: np.ndarray, c: np.ndarray, cov: np.ndarray,
              chi2_signal: float) -> Estimate:
    """The five hypotheses' fits (healthy first) as an :class:`Estimate`, σ from the covariances."""
    u = np.stack([c.real, c.imag], axis=1) / np.abs(c)[:, None]  # d|c| / d(Re c, Im c)
    var_c = np.einsum("ni,nij,nj->n", u, cov[:, 2:, 2:], u)
    sig_h, sig_mu, sig_c = _sd(cov[:, 0, 0]), _sd(cov[:, 1, 1]), _sd(var_c)
    fits = [GroupFit(float(chi[i]), float(h[i]), float(mu[i]), float(sig_h[i]), float(abs(c[i])),
                     float(sig_mu[i]), float(sig_c[i])) for i in range(1, 5)]
    return Estimate(fits, float(chi[0]), float(mu[0]), chi2_signal)
