"""What a model fit gives (:class:`Estimate`, a :class:`GroupFit` per group) and what it is asked
(:class:`FitRequest`): the records of :mod:`monitor.diagnosis.estimator`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import GROUPS
from .calibration import Calibration

__all__ = ["Estimate", "GroupFit", "FitRequest", "DOF"]


@dataclass(frozen=True)
class FitRequest:
    """One window to fit (:meth:`ModelEstimator.fit`'s arguments)."""

    z: np.ndarray  # (6,) complex amplitudes
    var: np.ndarray  # (6,) their noise variances
    omega: float  # rad/s
    prior: Estimate | None = None  # the previous window's fit
    cal: Calibration | None = None  # the screen's commissioning
    cov: np.ndarray | None = None  # (6, 6) errors correlated across the channels (an accelerometer layout's)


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
    chi2_signal: float = float("inf")  # χ² of no motion at all: 2·Σ|Z|²/v

    @property
    def scale(self) -> float:
        """Birge ratio max(1, χ²/dof) of the best fit: how far the misfit exceeds the noise."""
        return max(1.0, self.chi2_fault / DOF)

    @property
    def misfit(self) -> float:
        """Fraction of the (noise-weighted) motion the best hypothesis leaves unexplained."""
        return float(np.sqrt(self.chi2_fault / self.chi2_signal)) if self.chi2_signal > 0 else 1.0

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
