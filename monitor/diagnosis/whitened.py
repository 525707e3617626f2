"""The fit with correlated errors: amplitudes and model seen through a whitening matrix.

The window's noise is independent per channel (variances ``var``); the error an
accelerometer layout's sensitivity tolerance makes in the fused motion is not
(:func:`~monitor.dsp.fusion_error.sensitivity_covariance`). With both,
``C = diag(var) + cov = L Lᴴ`` and ``W = L⁻¹``: the weighted fit of ``W z`` to
``W G`` with unit weights is the generalised least squares of ``z`` to ``G``,
χ² = (z − cG)ᴴ C⁻¹ (z − cG). :class:`Whitened` wraps any
:class:`~monitor.diagnosis.gauss_newton.Response` so the Gauss-Newton iterate
runs unchanged.

>>> import numpy as np
>>> var, cov = np.array([1.0, 4.0]), np.array([[1.0, 1.0], [1.0, 1.0]])
>>> w = whitener(var, cov)
>>> bool(np.allclose(w @ (np.diag(var) + cov) @ w.conj().T, np.eye(2)))
True
>>> bool(np.allclose(whitener(var, np.zeros((2, 2))), np.diag(1 / np.sqrt(var))))   # nothing correlated: 1/σ
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gauss_newton import Response, Solved

__all__ = ["Whitened", "whitener"]


def whitener(var: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """(6, 6) ``W`` with W (diag(var) + cov) Wᴴ = I; raises ``LinAlgError`` when that is not positive definite."""
    return np.linalg.inv(np.linalg.cholesky(np.diag(np.maximum(np.asarray(var, float), 1e-300)) + cov))


@dataclass(frozen=True)
class Whitened:
    """``inner``'s responses and derivatives premultiplied by ``w`` (6, 6)."""

    inner: Response
    w: np.ndarray

    def evaluate(self, h: np.ndarray, mu: np.ndarray) -> tuple[Solved, np.ndarray]:
        solved, g = self.inner.evaluate(h, mu)
        return (*solved, g), g @ self.w.T  # the response as it is, for the derivatives

    def jacobian(self, solved: Solved, g: np.ndarray) -> np.ndarray:
        return np.einsum("ij,njk->nik", self.w, self.inner.jacobian(solved[:-1], solved[-1]))

    def take(self, rows: np.ndarray) -> Whitened:
        return Whitened(self.inner.take(rows), self.w)
