"""Rigid-body geometry of accelerometers on the box: which centroid motion each sensor sees.

A point at ``r`` (m, from the centroid, screen axes) of a rigid box moves
``u + θ × r`` (``../shared/paper/NOTES.md``), so its acceleration is
``a = a_c + α × r = a_c − [r]× α`` with the centroid's translation ``a_c`` and
angular acceleration ``α``. (Centripetal and gravity-tilt terms are below
1e-3 of the signal at 16 Hz and are left out.) Stacking the good sensors gives
a 3N × 6 matrix whose least-squares inverse fuses them into the six centroid
motions; three sensors not on one line observe all six.

>>> r = np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5], [-2.2, 0.2, -1.5]])
>>> q = np.array([1.0, -2.0, 0.1, 0.03, -0.02, 0.5])   # a_c (m/s²) and α (rad/s²)
>>> a = design(r) @ q                                    # what the four sensors read
>>> bool(np.allclose(fusion_matrix(r) @ a, q)), observes_all(r[:2]), observes_all(r[:3])
(True, False, True)
"""

from __future__ import annotations

import numpy as np

__all__ = ["design", "fusion_matrix", "observes_all", "amplification", "MIN_CONDITION"]

MIN_CONDITION = 1e-6  # smallest ÷ largest singular value below which a layout does not observe 6 DOF


def _skew(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def design(positions: np.ndarray) -> np.ndarray:
    """(3N, 6): the accelerations of sensors at ``positions`` (N, 3) m from the centroid motion q."""
    return np.vstack([np.hstack([np.eye(3), -_skew(r)]) for r in np.asarray(positions, float)])


def _singular(positions: np.ndarray) -> np.ndarray:
    return np.linalg.svd(design(positions), compute_uv=False) if len(positions) else np.zeros(1)


def observes_all(positions: np.ndarray) -> bool:
    """True when sensors at ``positions`` see all six motions (three or more, not on one line)."""
    s = _singular(np.asarray(positions, float))
    return len(s) == 6 and bool(s[-1] > MIN_CONDITION * s[0])


def fusion_matrix(positions: np.ndarray) -> np.ndarray:
    """(6, 3N): least-squares centroid motion from the stacked readings (call only when observable)."""
    return np.linalg.pinv(design(positions))


def amplification(positions: np.ndarray) -> np.ndarray:
    """(6,): each motion's noise RMS ÷ one sensor axis's, for white noise alike on every axis.

    The uncertainty a layout implies: the diagonal of (AᵀA)⁻¹, square-rooted; rad/m for
    the angles (a sensor 1.5 m out sees 1.5 m/s² per rad/s²).

    >>> r = np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5], [-2.2, 0.2, -1.5]])
    >>> [round(float(v), 2) for v in amplification(r)]
    [0.5, 0.5, 0.5, 0.33, 0.19, 0.23]
    """
    f = fusion_matrix(positions)
    return np.sqrt(np.einsum("ij,ij->i", f, f))
