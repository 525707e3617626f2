"""Parameters of one vibrating screen (defaults: the paper's Table 1).

A screen is described by its rigid-body inertia, the stiffness of one spring
group along X, Y, Z, the half-distances from the centroid to the groups, the
exciter (force amplitude, direction angle, angular speed) and Rayleigh damping.
Any field can be overridden from a TOML file::

    [screen]
    m_box_kg = 12210.0
    omega_rad_s = 101.578

>>> p = ScreenParams()
>>> round(p.drive_hz, 3)
16.167
>>> p.total_mass_kg
18442.0
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping

from ..errors import ParamsError
from ..user_files import read_user_text

__all__ = ["ScreenParams", "load_params"]

MAX_DELTA_M = 5.0  # m: the force line's offset from the centroid, at most about the box's half length


@dataclass(frozen=True)
class ScreenParams:
    """Physical parameters of a screen; SI units throughout."""

    m_box_kg: float = 12210.0  # m1, screen box
    m_material_kg: float = 6232.0  # m2, nominal material load
    j_x_kgm2: float = 29900.0
    j_y_kgm2: float = 64900.0
    j_z_kgm2: float = 38200.0
    k_x_n_m: float = 477806.0  # one spring group, along X
    k_y_n_m: float = 912710.0  # along Y (vertical)
    k_z_n_m: float = 477806.0  # along Z (lateral)
    d_x_m: float = 2.440  # |X| offset of every group from the centroid
    d_y_m: float = 0.318  # |Y| offset (groups are below the centroid)
    d_z_m: float = 2.147  # |Z| offset
    beta_deg: float = 45.0  # exciting-force direction above the X axis
    omega_rad_s: float = 101.578  # exciter angular speed
    force_n: float = 508280.0  # exciting-force amplitude f = 8 m0 r omega^2
    rayleigh_a: float = 0.02  # C = a M + b K
    rayleigh_b: float = 0.02
    # The paper does not give delta (the force line's offset from the centroid);
    # it is calibrated so that the healthy model gives this theta_z peak-to-peak.
    theta_z_pp_deg: float = 1.542e-2
    delta_m: float | None = None  # set to skip the calibration

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "delta_m" and v is None:
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ParamsError(f"{f.name} must be a finite number, got {v!r}")
            if f.name not in ("beta_deg", "delta_m") and v <= 0 and not f.name.startswith("rayleigh"):
                raise ParamsError(f"{f.name} must be > 0, got {v!r}")
            if f.name.startswith("rayleigh") and v < 0:  # negative damping feeds energy in: the motion grows
                raise ParamsError(f"{f.name} must be >= 0 (negative damping is unstable), got {v!r}")
            if f.name == "delta_m" and not abs(v) <= MAX_DELTA_M:
                raise ParamsError(f"delta_m (the force line's offset from the centroid) must be within "
                                  f"±{MAX_DELTA_M:g} m, got {v!r}")

    @property
    def total_mass_kg(self) -> float:
        return self.m_box_kg + self.m_material_kg

    @property
    def drive_hz(self) -> float:
        """Exciter frequency in Hz."""
        return self.omega_rad_s / (2 * math.pi)

    def with_overrides(self, values: Mapping[str, Any]) -> "ScreenParams":
        """A copy with ``values`` replaced; unknown keys raise :class:`ParamsError`."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParamsError(f"unknown screen parameter(s): {', '.join(unknown)}")
        return replace(self, **dict(values))


def load_params(path: str | Path) -> ScreenParams:
    """Read a TOML file; its ``[screen]`` table (or top level) overrides Table 1."""
    text = read_user_text(path, f"screen file {path}", ParamsError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParamsError(f"cannot read screen file {path}: {exc}") from None
    try:
        return ScreenParams().with_overrides(data.get("screen", data))
    except ParamsError as exc:
        raise ParamsError(f"screen file {path}: {exc}") from None
