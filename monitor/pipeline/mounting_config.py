"""The ``[mounting.<screen>.<sensor>]`` tables of the settings: each accelerometer's corrections.

::

    [mounting."*".feed-left]        # "*": every screen; a screen's own table wins
    sensitivity = [1.004, 0.998, 1.0]  # per sensor axis: actual ÷ nominal (calibration certificate)
    euler_deg = [0.0, 0.0, 90.0]       # or rotation = [[...], [...], [...]]: sensor axes → screen axes

``euler_deg`` are rotations about the screen's fixed X, then Y, then Z axes, degrees.

>>> m = parse_mountings({"*": {"fl": {"euler_deg": [0, 0, 90]}}, "s1": {"fl": {"sensitivity": [1.01, 1, 1]}}})
>>> [[round(v, 6) for v in row] for row in m["*"]["fl"].rotation][0], m["s1"]["fl"].sensitivity
([0.0, -1.0, 0.0], (1.01, 1.0, 1.0))
>>> parse_mountings({"s1": {"fl": {"sensitivity": [0, 1, 1]}}})
Traceback (most recent call last):
...
monitor.errors.ConfigError: [mounting.s1.fl] sensitivity must be 3 numbers in 0.5..2, got [0, 1, 1]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..constants import SENSITIVITY_RANGE, valid_screen_id
from ..dsp.mounting import IDENTITY, Mounting
from ..errors import ConfigError

__all__ = ["parse_mountings", "mountings_to_toml", "mountings_of", "Mountings"]

Mountings = Mapping[str, Mapping[str, Mounting]]  # screen id or "*" -> sensor name -> mounting


def parse_mountings(doc: Any) -> dict[str, dict[str, Mounting]]:
    """The ``[mounting]`` table, validated; raises :class:`ConfigError` naming the table and key."""
    if not isinstance(doc, dict):
        raise ConfigError("[mounting] must be a table of screens")
    out: dict[str, dict[str, Mounting]] = {}
    for sid, sensors in doc.items():
        if sid != "*" and not valid_screen_id(sid) or not isinstance(sensors, dict):
            raise ConfigError(f"[mounting.{sid}] must be a screen id (or \"*\") holding sensor tables")
        out[sid] = {}
        for name, table in sensors.items():
            where = f"[mounting.{sid}.{name}]"
            if not valid_screen_id(name) or not isinstance(table, dict):
                raise ConfigError(f"{where} must be a sensor name holding a table")
            out[sid][name] = _mounting(table, where)
    return out


def _mounting(table: dict[str, Any], where: str) -> Mounting:
    unknown = sorted(set(table) - {"sensitivity", "rotation", "euler_deg"})
    if unknown:
        raise ConfigError(f"{where} unknown key(s): {', '.join(unknown)}")
    if "rotation" in table and "euler_deg" in table:
        raise ConfigError(f"{where} give rotation or euler_deg, not both")
    sens = table.get("sensitivity", [1.0, 1.0, 1.0])
    lo, hi = SENSITIVITY_RANGE
    if not _numbers(sens, 3) or not all(lo <= v <= hi for v in sens):
        raise ConfigError(f"{where} sensitivity must be 3 numbers in {lo:g}..{hi:g}, got {sens!r}")
    rot: Any = IDENTITY
    if "euler_deg" in table:
        e = table["euler_deg"]
        if not _numbers(e, 3):
            raise ConfigError(f"{where} euler_deg must be 3 numbers (degrees), got {e!r}")
        rot = Rotation.from_euler("xyz", e, degrees=True).as_matrix()
    elif "rotation" in table:
        r = table["rotation"]
        m = np.array(r, dtype=float) if isinstance(r, list) and all(
            _numbers(row, 3) and max(map(abs, row)) <= 1.01 for row in r) else None  # a rotation's entries
        if m is None or m.shape != (3, 3) or not np.allclose(m @ m.T, np.eye(3), atol=1e-3) or np.linalg.det(m) < 0:
            raise ConfigError(f"{where} rotation must be a 3x3 rotation matrix (orthonormal, det +1), got {r!r}")
        rot = m
    rows = tuple(tuple(float(v) for v in row) for row in np.asarray(rot))
    return Mounting(tuple(float(v) for v in sens), rows)  # type: ignore[arg-type]


def _numbers(v: Any, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


def mountings_of(mountings: Mountings, screen_id: str) -> dict[str, Mounting]:
    """One screen's sensor corrections: the ``"*"`` tables, overridden by the screen's own."""
    return {**mountings.get("*", {}), **mountings.get(screen_id, {})}


def mountings_to_toml(mountings: Mountings) -> list[str]:
    """TOML lines that :func:`parse_mountings` reads back to the same corrections."""
    out = []
    for sid, sensors in mountings.items():
        for name, m in sensors.items():
            out += [f'[mounting."{sid}".{name}]', f"sensitivity = {list(m.sensitivity)!r}",
                    f"rotation = {[list(row) for row in m.rotation]!r}", ""]
    return out
