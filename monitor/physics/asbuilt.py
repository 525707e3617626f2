"""An as-built screen: a real screen's tolerances drawn from a seed, and its own physics.

No real screen is the drawing. :func:`draw` picks, from a seed, what a plant's
screen would differ by: per-group, per-axis spring stiffness (±3 %), spring seat
positions (±1 cm per axis), box mass (±2 %) and inertia (±3 %), the exciter's
line of action (offset δ ±10 %, angle ±1°), sensor gains (±2 % per channel) and
slow sensor offset drift. Material lies on a deck above the centroid, so it adds
inertia about the box's centroid and couples translation with rotation: not the
"inertia scales with the total mass" that the estimator's nominal model assumes.

:class:`AsBuiltModel` is a :class:`~monitor.physics.model.ScreenModel` whose mass,
stiffness and force come from those draws; the simulator integrates it like the
nominal one. Health still scales a group's (as-built) stiffness, so a group at
70 % of its commissioned stiffness has health 0.70.

>>> ab = draw(3)
>>> m = AsBuiltModel(tolerances=ab)
>>> y = m.harmonic()
>>> bool(abs(y[3]) > 0)          # an as-built healthy screen rocks a little
True
>>> draw(3) == ab                 # the same seed, the same screen
True
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..constants import GROUPS
from .model import ScreenModel, group_positions
__all__ = ["AsBuilt", "AsBuiltModel", "SensorErrors", "TOLERANCES", "draw"]

TOLERANCES = {  # half-widths of the uniform draws
    "stiffness": 0.03,  # per group, per axis, relative
    "position_m": 0.01,  # spring seat offset per axis
    "box_mass": 0.02,
    "inertia": 0.03,
    "delta": 0.10,  # exciter line offset, relative
    "beta_deg": 1.0,
    "sensor_gain": 0.02,
}


@dataclass(frozen=True)
class AsBuilt:
    """What one real screen differs by from its drawing (the truth of a simulation)."""

    seed: int
    stiffness: tuple[tuple[float, float, float], ...]  # per group A..D, (kx, ky, kz) × nominal
    position_m: tuple[tuple[float, float, float], ...]  # per group, seat offset from drawing, m
    box_mass: float  # × nominal m1
    inertia: tuple[float, float, float]  # box's own Jx, Jy, Jz × nominal share
    delta: float  # exciter offset × calibrated δ
    beta_deg: float  # exciter angle offset, degrees
    deck_height_m: float  # material centroid above the box centroid
    deck_x_m: float  # material centroid along X (bed heavier at the feed end: > 0)
    sensor_gain: tuple[float, ...]  # per channel x, y, z, θx, θy, θz
    drift_um: float = 30.0  # slow sensor offset drift amplitude, µm or µrad

    def to_dict(self) -> dict:
        return asdict(self)


def draw(seed: int, scale: float = 1.0) -> AsBuilt:
    """Tolerances of one as-built screen (``scale`` × the usual half-widths)."""
    rng = np.random.default_rng([int(seed), 4242])
    t = {k: v * scale for k, v in TOLERANCES.items()}

    def u(half: float, n: int = 1) -> np.ndarray:
        return rng.uniform(-half, half, n)

    return AsBuilt(
        seed=int(seed),
        stiffness=tuple(_triple(1 + u(t["stiffness"], 3)) for _ in GROUPS),
        position_m=tuple(_triple(u(t["position_m"], 3)) for _ in GROUPS),
        box_mass=float(1 + u(t["box_mass"])[0]),
        inertia=_triple(1 + u(t["inertia"], 3)),
        delta=float(1 + u(t["delta"])[0]),
        beta_deg=float(u(t["beta_deg"])[0]),
        deck_height_m=float(rng.uniform(0.25, 0.55)),
        deck_x_m=float(rng.uniform(-0.1, 0.4)),
        sensor_gain=tuple(float(v) for v in 1 + u(t["sensor_gain"], 6)),
    )


def _triple(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _skew(r: np.ndarray) -> np.ndarray:
    """[r]× such that [r]× v = r × v."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


@dataclass
class AsBuiltModel(ScreenModel):
    """The physics of one as-built screen (see the module docstring)."""

    tolerances: AsBuilt = field(default_factory=lambda: draw(0))

    def __post_init__(self) -> None:
        nominal = ScreenModel(self.params)
        self.nominal_delta_m = nominal.delta_m
        ab, p = self.tolerances, self.params
        pos = group_positions(p) + np.array(ab.position_m)
        k = np.zeros((4, 6, 6))
        for g, r in enumerate(pos):
            kax = np.array([p.k_x_n_m, p.k_y_n_m, p.k_z_n_m]) * np.array(ab.stiffness[g])
            for j in range(3):
                e = np.zeros(3)
                e[j] = 1.0
                a = np.concatenate([e, np.cross(r, e)])
                k[g] += kax[j] * np.outer(a, a)
        self._groups_k = k
        b = math.radians(p.beta_deg + ab.beta_deg)
        self._force_dir = np.array([math.cos(b), math.sin(b), 0.0, 0.0, 0.0, 0.0])
        self.delta_m = nominal.delta_m * ab.delta
        # the box alone: its share of the nominal inertia (the drawing's figures are for box + load)
        share = p.m_box_kg / p.total_mass_kg
        self._m_box = p.m_box_kg * ab.box_mass
        self._j_box = np.diag([p.j_x_kgm2, p.j_y_kgm2, p.j_z_kgm2]) * share * np.array(ab.inertia)

    def mass_matrix(self, mass_factor: float = 1.0) -> np.ndarray:
        """M about the box centroid with the material as a plate on the deck (kg, kg·m²)."""
        p, ab = self.params, self.tolerances
        mm = mass_factor * p.m_material_kg
        r = np.array([ab.deck_x_m, ab.deck_height_m, 0.0])
        length, width = 2.2 * p.d_x_m, 1.8 * p.d_z_m  # deck plate, m
        j_plate = mm / 12 * np.diag([width**2, length**2 + width**2, length**2])
        j = self._j_box + j_plate + mm * (r @ r * np.eye(3) - np.outer(r, r))
        out = np.zeros((6, 6))
        out[:3, :3] = (self._m_box + mm) * np.eye(3)
        out[:3, 3:] = -mm * _skew(r)
        out[3:, :3] = mm * _skew(r)
        out[3:, 3:] = j
        return out


class SensorErrors:
    """What an as-built screen's sensors add: a gain error per channel and slow offset drift."""

    def __init__(self, ab: AsBuilt, seed: int):
        rng = np.random.default_rng([seed, ab.seed, 31337])
        self.gain = np.array(ab.sensor_gain)[:, None]
        self.periods = rng.uniform(30.0, 300.0, (6, 2))  # s
        self.phases = rng.uniform(0, 2 * math.pi, (6, 2))
        self.amp = ab.drift_um * 1e-6  # m or rad

    def apply(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The six channels ``q`` (6, n) as measured at times ``t`` (n,) s since the start."""
        arg = 2 * math.pi * t[None, :, None] / self.periods[:, None, :] + self.phases[:, None, :]
        return self.gain * q + self.amp * np.sin(arg).mean(axis=-1)
