"""A commissioned screen's healthy motion, and faults seen against it.

No real screen is its drawing: against the nominal model a healthy as-built screen
is off by about 1 % of its motion, a hundred times the sensors' noise, and looks
faulty or unexplainable. Commissioning (:mod:`monitor.diagnosis.commissioning`)
learns the screen's own healthy motion per unit force,

    H(μ, ω) = h0 + (μ − mu_ref)·v + (ω/omega_ref − 1)·w        (complex, per channel)

with μ the material-mass factor, and where the material sits (its mass matrix).
A fault hypothesis is that motion carried through the model's dynamic stiffness
with the group weakened, G = D(h, μ)⁻¹·D(1, μ)·H(μ, ω) (:class:`Transferred`):
exactly H at h = 1, and the lost stiffness acts on the motion the springs really
have. The model supplies only how a weakened group changes the motion, so health
is relative to the commissioned springs.

>>> import numpy as np
>>> cal = Calibration(np.ones(6, complex), np.zeros(6, complex), np.zeros(6, complex), 100.0, 1.0, (0.8, 1.2))
>>> cal.at(np.array([1.1]), 100.0).shape
(1, 6)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gauss_newton import Linearised, Solved

__all__ = ["Calibration", "Transferred"]


@dataclass(frozen=True)
class Calibration:
    """The learned healthy screen (see the module docstring); complex vectors (6,), per unit force."""

    h0: np.ndarray  # healthy motion at commissioning load and speed
    v: np.ndarray  # its change per unit material-mass factor
    w: np.ndarray  # its change per relative speed change
    omega_ref: float  # rad/s, commissioning's mean running speed
    mu_ref: float  # commissioning's mean material-mass factor (from the size of the motion)
    mu_range: tuple[float, float]  # the material-mass factors a fit may use (about what commissioning saw)
    m_material: np.ndarray | None = None  # (6, 6) the material's mass matrix per unit μ, as located

    def at(self, mu: np.ndarray, omega: float) -> np.ndarray:
        """H for an array of μ: (..., 6) complex."""
        m = np.asarray(mu, float)[..., None]
        return self.h0 + self.v * (m - self.mu_ref) + self.w * (omega / self.omega_ref - 1.0)


@dataclass(frozen=True)
class Transferred:
    """A commissioned screen's response G = D(h, μ)⁻¹ D(1, μ) H(μ, ω) and its derivatives."""

    lin: Linearised  # the model's dynamic stiffness per hypothesis (its load vector is not used)
    cal: Calibration
    omega: float

    def evaluate(self, h: np.ndarray, mu: np.ndarray) -> tuple[Solved, np.ndarray]:
        lin = self.lin
        big_h = self.cal.at(mu, self.omega)
        ds = lin.d0 + h[:, None, None] * lin.dd_h + mu[:, None, None] * lin.dd_mu
        d_ref = lin.d0 + lin.dd_h + mu[:, None, None] * lin.dd_mu
        g = np.linalg.solve(ds, d_ref @ big_h[..., None])[..., 0]
        return (ds, d_ref, big_h), g

    def jacobian(self, solved: Solved, g: np.ndarray) -> np.ndarray:
        """dG/dh = −D⁻¹ (∂D/∂h) G; dG/dμ = D⁻¹ (D(1, μ)·v + (∂D/∂μ)(H − G))."""
        ds, d_ref, big_h = solved
        lin = self.lin
        rhs = np.stack([-(lin.dd_h @ g[..., None])[..., 0],
                        (d_ref @ self.cal.v) + (lin.dd_mu @ (big_h - g)[..., None])[..., 0]], axis=-1)
        return np.linalg.solve(ds, rhs)

    def take(self, rows: np.ndarray) -> Transferred:
        """The hypotheses ``rows`` (indices, repeats allowed)."""
        return Transferred(self.lin.take(rows), self.cal, self.omega)
