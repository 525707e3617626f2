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

Whether the sensors are within the tolerance at all (the fit may allow for it only then): a block of four
corner sensors off by 0.3 % each on a screen that rocks as a faulty one does (0.1–0.2 m/s² along Z at the
corners), then with one's Z axis flipped:

>>> rocking = z + np.array([0, 0, 0, 1e-5, 1e-5j, 0])
>>> t = np.arange(100) / 1000.0
>>> x = np.real(np.outer(design(r) @ rocking, np.exp(2j * np.pi * 16 * t))) * -(2 * np.pi * 16) ** 2   # m/s²
>>> off = 1 + 0.003 * np.array([1, -1, 1, -1, 1, 1, -1, 1, -1, -1, -1, 1])[:, None]
>>> from monitor.dsp.geometry import Geometry
>>> g, names = Geometry(), ("a", "b", "c", "d")
>>> _ = g.learn(names, r)
>>> fit = misfit(x * off, g.miss_basis(names), aligned, 0.003, noise=0.003)
>>> flipped = np.where(np.arange(12)[:, None] == 2, -1.0, 1.0)   # the first sensor's Z
>>> bad = misfit(x * off * flipped, g.miss_basis(names), aligned, 0.003, noise=0.003)
>>> round(fit, 1), round(bad)   # all errors at ±t: about 3 × (3N − 6), never above 9N = 36 but for the noise
(20.6, 5242)
"""

from __future__ import annotations

import numpy as np

__all__ = ["sensitivity_covariance", "misfit", "SENSOR_NOISE"]

SENSOR_NOISE = 0.02  # m/s² RMS per axis over the whole band: a good sensor's white noise (0.003 in the rigid band
# at 1 kHz and a 16 Hz speed: Fusion.rigid_share)


def sensitivity_covariance(fusion: np.ndarray, design: np.ndarray, rotations: np.ndarray, z: np.ndarray,
                           tolerance: float) -> np.ndarray:
    """(6, 6) real symmetric: the covariance E[Δz Δz̄ᵀ] of the fused motion ``z`` (6,) complex (m, rad) that
    sensitivity errors within ±``tolerance`` (relative, per sensor axis) make, for sensors with fusion matrix
    ``fusion`` (6, 3N), design matrix ``design`` (3N, 6) and mountings ``rotations`` (N, 3, 3), sensor axes to
    the screen's."""
    a = (design @ z).reshape(-1, 3)  # each sensor's motion, screen axes
    own = np.abs(np.einsum("nji,nj->ni", rotations, a)) ** 2  # |Rᵢᵀ aᵢ|²: along the sensor's own axes
    f = fusion.reshape(6, -1, 3)  # the columns of each sensor's three readings
    return np.einsum("ani,nij,bnj->ab", f, _error_blocks(rotations, own, tolerance), f)


def misfit(x: np.ndarray, miss: np.ndarray, rotations: np.ndarray, tolerance: float, noise: float) -> float:
    """How far the stacked readings ``x`` (3N, n) m/s² (screen axes, in the rigid band) of sensors with mountings
    ``rotations`` (as above) are from one rigid motion, against what sensitivity errors within ±``tolerance``
    and ``noise`` (m/s² RMS per axis) would make: χ² per sample of the miss ``missᵀ x`` (``miss``: (3N, 3N − 6),
    :meth:`~monitor.dsp.geometry.Geometry.miss_basis`), whitened by its covariance. Within the tolerance it
    is about its degrees of freedom, 3N − 6 (never above 3 · 3N but for the noise); a flipped or miswired
    axis, a sensor turned on its mounting, or sensitivities well beyond the tolerance make it far larger."""
    q, n = miss, len(rotations)
    own = np.mean(np.einsum("nji,njt->nit", rotations, x.reshape(n, 3, -1)) ** 2, axis=2)
    qs = q.reshape(n, 3, -1)
    cov = np.einsum("nia,nij,njb->ab", qs, _error_blocks(rotations, own, tolerance), qs) + noise**2 * np.eye(q.shape[1])
    y = q.T @ x
    return float(np.sum(y * np.linalg.solve(cov, y)) / x.shape[1])


def _error_blocks(rotations: np.ndarray, own: np.ndarray, tolerance: float) -> np.ndarray:
    """(N, 3, 3): each sensor's error covariance in the screen's axes, from its motion's mean square ``own``
    (N, 3) along its own axes, for errors uniform within ±``tolerance``."""
    return np.einsum("nij,nj,nkj->nik", rotations, tolerance**2 / 3.0 * own, rotations)
