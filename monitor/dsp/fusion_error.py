"""What the sensors' sensitivity tolerance does to the fused motion: its error covariance, for the fit.

A sensor whose axis reads ``1 + δ`` times the truth (``δ`` within ±``tolerance``
after the calibration settings) adds ``δ`` times its own motion to its reading;
the fusion carries that into the six centroid motions. The error is not noise:
it stays while the sensor stays, and the corners' errors of ±0.3 % make a rigid-
looking rocking as large as a fault's (the fault's rocking is 0.05–0.25 m/s² at
the sensors against about 20 m/s² of main motion, on four corner sensors). Taken as
each window's uncertainty, the covariance lets the fit lean on what the errors
cannot fake (the generalised least squares of
:meth:`~monitor.diagnosis.estimator.ModelEstimator.fit`).

With ``δ`` uniform in ±t (variance t²/3) and independent per sensor axis, the error
of sensor i's reading in the screen's axes is ``R_i diag(δ_i) R_iᵀ a_i`` (``R_i``: its
mounting, ``a_i = D_i z`` its motion), so the fused motion's covariance is
``F · blockdiag(t²/3 · R_i diag(|R_iᵀ a_i|²) R_iᵀ) · Fᵀ``.

>>> from monitor.physics.rigid_body import design, fusion_matrix
>>> r = np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5], [-2.2, 0.2, -1.5]])
>>> z = np.array([2e-3, 1.8e-3j, 0.0, 1e-6, 1e-6, 1.4e-5], complex)   # m and rad
>>> aligned = np.tile(np.eye(3), (4, 1, 1))                               # sensor axes = screen axes
>>> c = sensitivity_covariance(fusion_matrix(r), design(r), aligned, z, 0.003)
>>> bool(np.allclose(c, c.T)), bool(np.linalg.eigvalsh(c).min() >= -1e-30)
(True, True)
>>> round(float(np.sqrt(c[0, 0]) / abs(z[0])), 5)   # x: about the mean of four sensors' errors, each 0.003/√3 of it
0.00087
>>> bool(np.all(sensitivity_covariance(fusion_matrix(r), design(r), aligned, z, 0.0) == 0))
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["sensitivity_covariance"]


def sensitivity_covariance(fusion: np.ndarray, design: np.ndarray, rotations: np.ndarray, z: np.ndarray,
                           tolerance: float) -> np.ndarray:
    """(6, 6) real symmetric: the covariance E[Δz Δz̄ᵀ] of the fused motion ``z`` (6,) complex (m, rad) that
    sensitivity errors within ±``tolerance`` (relative, per sensor axis) make, for sensors with fusion matrix
    ``fusion`` (6, 3N), design matrix ``design`` (3N, 6) and mountings ``rotations`` (N, 3, 3), sensor axes to
    the screen's."""
    a = (design @ z).reshape(-1, 3)  # each sensor's motion, screen axes
    own = np.abs(np.einsum("nji,nj->ni", rotations, a)) ** 2  # |Rᵢᵀ aᵢ|²: along the sensor's own axes
    blocks = np.einsum("nij,nj,nkj->nik", rotations, tolerance**2 / 3.0 * own, rotations)  # per sensor, screen axes
    f = fusion.reshape(6, -1, 3)  # the columns of each sensor's three readings
    return np.einsum("ani,nij,bnj->ab", f, blocks, f)
