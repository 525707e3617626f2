"""The paper's 6-DOF rigid-body model ``M q'' + C q' + K q = Q``, built from geometry.

Coordinates (``../shared/paper/NOTES.md``): origin at the centroid, X along the
screen toward the feed end, Y up, Z lateral (right-handed); q = (x, y, z, θx,
θy, θz) in m and rad. Groups A (+dx, −dy, +dz) and B (+dx, −dy, −dz) are at the
feed end, C (−dx, −dy, −dz) and D (−dx, −dy, +dz) at the discharge end.

K is not transcribed from the paper (its printed matrix has a typo and mixed
signs): a group at r with stiffness k_j along axis e_j adds h·k_j·a·aᵀ with
a = [e_j; r × e_j]. Health h (0 < h ≤ 1) scales all three stiffnesses of a group.

The material-mass factor μ scales the material mass m2; the moments of inertia
scale with the total mass (material spread like the box).

Harmonic convention: the force is Q̂·sin(ωt) and the steady response is
q(t) = Re(Y·e^{iωt}); peak-to-peak is 2|Y|.

>>> m = ScreenModel()
>>> pp = 2 * abs(m.harmonic())
>>> [round(float(v) * 1e3, 3) for v in pp[:2]]   # x_pp, y_pp in mm (paper: 3.81, 3.85)
[3.816, 3.848]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..constants import GROUPS
from ..errors import ModelError
from .params import ScreenParams

__all__ = ["ScreenModel", "dynamic_stiffness", "group_positions", "group_stiffness", "health_vector",
           "peak_to_peak", "ellipse_slope"]

HEALTHY = np.ones(4)
MAX_PP_M = 0.1  # m: a healthy screen's steady translation peak-to-peak beyond which the parameters are wrong
MAX_PP_RAD = 0.1  # rad: the same for its rotations (the paper's θz: 2.7e-4 rad)
HealthLike = dict[str, float] | np.ndarray | None  # per group A..D; a dict names the weakened ones


def dynamic_stiffness(k: np.ndarray, m: np.ndarray, omega: float, a: float, b: float) -> np.ndarray:
    """D = K − ω²M + iω(aM + bK): the harmonic balance matrix, D·Y = −i·Q̂ (broadcasts).

    ``k`` in N/m (N·m/rad), ``m`` in kg (kg·m²), ``omega`` in rad/s; ``a``, ``b`` the
    Rayleigh coefficients of C = a·M + b·K.
    """
    return k - omega**2 * m + 1j * omega * (a * m + b * k)


def group_positions(p: ScreenParams) -> np.ndarray:
    """Positions of groups A..D relative to the centroid, shape (4, 3), m."""
    sx = np.array([1, 1, -1, -1])
    sz = np.array([1, -1, -1, 1])
    return np.stack([sx * p.d_x_m, -np.full(4, p.d_y_m), sz * p.d_z_m], axis=1)


def group_stiffness(p: ScreenParams) -> np.ndarray:
    """Each group's healthy 6×6 stiffness contribution, shape (4, 6, 6), N/m and N·m/rad."""
    k = (p.k_x_n_m, p.k_y_n_m, p.k_z_n_m)
    out = np.zeros((4, 6, 6))
    for g, r in enumerate(group_positions(p)):
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1.0
            a = np.concatenate([e, np.cross(r, e)])
            out[g] += k[j] * np.outer(a, a)
    return out


def health_vector(health: dict[str, float] | np.ndarray | None) -> np.ndarray:
    """Health per group A..D as an array; a dict names only the weakened groups."""
    if health is None:
        return HEALTHY.copy()
    if isinstance(health, dict):
        unknown = set(health) - set(GROUPS)
        if unknown:
            raise ModelError(f"unknown spring group(s) {sorted(unknown)}; groups are A, B, C, D")
        h = np.array([float(health.get(g, 1.0)) for g in GROUPS])
    else:
        h = np.asarray(health, dtype=float)
    if h.shape[-1] != 4 or not np.all((h > 0) & (h <= 1.0 + 1e-12)):
        raise ModelError(f"health must be 4 values in (0, 1], got {h}")
    return h


@dataclass
class ScreenModel:
    """A screen's matrices, with δ calibrated from the paper's θz_pp unless given."""

    params: ScreenParams = field(default_factory=ScreenParams)
    delta_m: float = field(init=False)

    def __post_init__(self) -> None:
        self._groups_k = group_stiffness(self.params)
        self._force_dir = self._unit_force()
        self.delta_m = self.params.delta_m if self.params.delta_m is not None else self._calibrate_delta()
        pp = peak_to_peak(self.harmonic())
        if not (np.all(pp[:3] <= MAX_PP_M) and np.all(pp[3:] <= MAX_PP_RAD)):  # NaN, inf too: such a screen
            p = self.params  # would write blocks no monitor takes
            raise ModelError(f"these parameters give a steady motion of {float(np.max(pp[:3])):.3g} m and "
                             f"{float(np.max(pp[3:])):.3g} rad peak-to-peak (a screen moves a few mm and 1e-4 rad, at "
                             f"most {MAX_PP_M:g} m and {MAX_PP_RAD:g} rad): check force_n = {p.force_n:g}, delta_m, the "
                             "masses, inertias, stiffnesses and omega_rad_s")

    # --- matrices -----------------------------------------------------------
    def mass_matrix(self, mass_factor: float = 1.0) -> np.ndarray:
        """M for material mass μ·m2, kg and kg·m²."""
        p = self.params
        if not 0.0 <= mass_factor < 10.0:
            raise ModelError(f"mass factor must be in [0, 10), got {mass_factor}")
        m = p.m_box_kg + mass_factor * p.m_material_kg
        s = m / p.total_mass_kg
        return np.diag([m, m, m, s * p.j_x_kgm2, s * p.j_y_kgm2, s * p.j_z_kgm2])

    def stiffness_matrix(self, health: HealthLike = None) -> np.ndarray:
        """K for the given group health (dict or 4-array; broadcasts over leading axes)."""
        h = health_vector(health)
        return np.tensordot(h, self._groups_k, axes=([-1], [0]))

    def damping_matrix(self, mass: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
        """Rayleigh damping C = a·M + b·K."""
        return self.params.rayleigh_a * mass + self.params.rayleigh_b * stiffness

    def _unit_force(self) -> np.ndarray:
        b = math.radians(self.params.beta_deg)
        return np.array([math.cos(b), math.sin(b), 0.0, 0.0, 0.0, 0.0])

    def force_vector(self, force_factor: float = 1.0) -> np.ndarray:
        """Q̂ in Q(t) = Q̂·sin(ωt): force f·(cos β, sin β, 0) and moment f·δ·cos β about Z."""
        q = self._force_dir.copy()
        q[5] = self.delta_m * q[0]
        return force_factor * self.params.force_n * q

    # --- frequency domain ---------------------------------------------------
    def harmonic(self, health: HealthLike = None, mass_factor: float = 1.0, omega: float | None = None,
                 force_factor: float = 1.0) -> np.ndarray:
        """Complex steady-state amplitudes Y (6,), q(t) = Re(Y e^{iωt}); health may be (n, 4)."""
        w = self.params.omega_rad_s if omega is None else float(omega)
        m = self.mass_matrix(mass_factor)
        k = self.stiffness_matrix(health)
        d = dynamic_stiffness(k, m, w, self.params.rayleigh_a, self.params.rayleigh_b)
        rhs = -1j * self.force_vector(force_factor)
        if d.ndim == 2:
            return np.linalg.solve(d, rhs)
        return np.linalg.solve(d, np.broadcast_to(rhs, d.shape[:-1])[..., None])[..., 0]

    def frequency_response(self, omegas: np.ndarray, health: HealthLike = None, mass_factor: float = 1.0) -> np.ndarray:
        """Y at each angular speed in ``omegas`` (rad/s); force ∝ ω² as for an eccentric exciter."""
        w0 = self.params.omega_rad_s
        return np.array([self.harmonic(health, mass_factor, w, (w / w0) ** 2) for w in omegas])

    def modes(self, health: HealthLike = None, mass_factor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Undamped natural frequencies (Hz, ascending) and mass-normalised mode shapes (columns)."""
        from scipy.linalg import eigh

        lam, phi = eigh(self.stiffness_matrix(health), self.mass_matrix(mass_factor))
        return np.sqrt(np.clip(lam, 0, None)) / (2 * math.pi), phi

    def _calibrate_delta(self) -> float:
        from scipy.optimize import brentq  # here, not at the top: the command line loads this module

        target = math.radians(self.params.theta_z_pp_deg) / 2

        def err(delta: float) -> float:
            self.delta_m = delta
            return abs(self.harmonic()[5]) - target

        lo, hi = err(0.0), err(10.0)
        if not (lo <= 0.0 <= hi or hi <= 0.0 <= lo):  # no root between (NaN fails both; no product to overflow)
            p = self.params
            raise ModelError(f"no exciter offset delta_m in 0..10 m gives theta_z_pp_deg = {p.theta_z_pp_deg:g} with "
                             f"these parameters (omega_rad_s = {p.omega_rad_s:g}, in rad/s; force_n = "
                             f"{p.force_n:g}): check them, or give delta_m")
        return float(brentq(err, 0.0, 10.0, xtol=1e-12))


def peak_to_peak(y: np.ndarray) -> np.ndarray:
    """Peak-to-peak of a harmonic amplitude vector: 2|Y|."""
    return 2.0 * np.abs(y)


def ellipse_slope(horizontal: complex, vertical: complex) -> float:
    """Slope of the long axis of the Lissajous ellipse (Re(h e^{iωt}), Re(v e^{iωt})).

    The sign is that of the covariance Re(h·v̄); it does not depend on which
    signal is on the horizontal axis. The project plots θz horizontally.

    >>> round(ellipse_slope(1.0, 0.5), 9), abs(ellipse_slope(1.0, -0.5j))
    (0.5, 0.0)
    """
    vh, vv = abs(horizontal) ** 2, abs(vertical) ** 2
    cov = (horizontal * np.conj(vertical)).real
    return float(np.tan(0.5 * np.arctan2(2 * cov, vh - vv)))
