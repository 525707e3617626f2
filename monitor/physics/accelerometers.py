"""Simulated accelerometers on the box: a layout, its sensors' errors and faults, their readings.

A :class:`Layout` (``monitor simulate --accel LAYOUT.toml``)::

    noise = 0.02               # m/s² RMS per axis and sample
    gravity = true             # DC-coupled sensors read +9.81 m/s² along Y at rest
    sensitivity_error = 0.003  # each axis's sensitivity drawn within ±0.3 % (from the scenario's seed)

    [[sensor]]
    name = "feed-left"
    position = [2.2, 0.2, 1.5]     # m from the centroid, screen axes
    euler_deg = [0.0, 0.0, 0.0]    # mounting: sensor axes → screen axes (about X, then Y, then Z)
    offset = [0.05, 0.0, -0.02]    # m/s², constant
    fault = "flip:y"               # dead | missing | loose | flip:AXIS | swap:AXES | gain:G | drift:PER_MIN
    fault_onset_s = 20.0

A sensor reads ``S · Rᵀ (a_c + α × r + g) + offset + noise``; its fault takes over
from ``fault_onset_s``: ``dead`` reads noise only, ``missing`` leaves the blocks,
``loose`` rattles (a half-wave of its own motion and impacts), ``flip:y`` negates
an axis, ``swap:xy`` swaps two (miswired), ``gain:0.5`` scales all three,
``drift:0.05`` changes the gain by 5 % per minute.

>>> lay = parse_layout('[[sensor]]\\nname = "a"\\nposition = [1, 0, 0]\\nfault = "flip:x"')
>>> lay.sensors[0].fault, len(default_layout().sensors)
('flip:x', 4)
>>> parse_layout('[[sensor]]\\nname = "a"\\nposition = [1, 0]', "lay.toml")
Traceback (most recent call last):
...
monitor.errors.ScenarioError: lay.toml: sensor 'a': position must be 3 numbers (m, within ±50), got [1, 0]
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ..constants import MAX_POSITION_M, SENSITIVITY_RANGE
from ..errors import ScenarioError
from .rigid_body import design

__all__ = ["Layout", "SensorSpec", "parse_layout", "default_layout", "readings", "GRAVITY", "FAULTS"]

GRAVITY = 9.81  # m/s²
FAULTS = re.compile(r"(dead|missing|loose|flip:[xyz]|swap:(xy|xz|yz)|gain:[0-9]*\.?[0-9]+|drift:-?[0-9]*\.?[0-9]+)?")
MAX_FACTOR = 100.0  # the largest gain:G, and drift:PER_MIN either way
MAX_OFFSET = 1000.0  # m/s² (about 100 g): a constant offset beyond it is a wrong unit
AXIS = {"x": 0, "y": 1, "z": 2}
EYE = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class SensorSpec:
    """One sensor as mounted, and what is wrong with it (the truth of a simulation)."""

    name: str
    position: tuple[float, float, float]
    sensitivity: tuple[float, float, float] = (1.0, 1.0, 1.0)  # actual ÷ nominal, per sensor axis
    rotation: tuple[tuple[float, float, float], ...] = EYE  # sensor axes → screen axes
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s²
    fault: str = ""
    fault_onset_s: float = 0.0


@dataclass(frozen=True)
class Layout:
    sensors: tuple[SensorSpec, ...]
    noise: float = 0.02  # m/s² RMS per axis and sample
    gravity: bool = True
    sensitivity_error: float = 0.0  # half-width of the drawn sensitivity errors, relative

    def realised(self, seed: int) -> "Layout":
        """The layout with each sensor's sensitivity error drawn from ``seed`` (the truth to record)."""
        if not self.sensitivity_error:
            return self
        rng = np.random.default_rng([int(seed), 777])
        e = self.sensitivity_error
        return replace(self, sensitivity_error=0.0, sensors=tuple(
            replace(s, sensitivity=tuple(float(v) * (1 + rng.uniform(-e, e)) for v in s.sensitivity))  # type: ignore[arg-type]
            for s in self.sensors))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def default_layout(noise: float = 0.02, sensitivity_error: float = 0.0) -> Layout:
    """Four sensors near the corners of the side plates, at (±2.2, 0.2, ±1.5) m."""
    corners = [("feed-left", 2.2, 1.5), ("feed-right", 2.2, -1.5), ("discharge-left", -2.2, 1.5),
               ("discharge-right", -2.2, -1.5)]
    return Layout(tuple(SensorSpec(n, (x, 0.2, z)) for n, x, z in corners), noise, True, sensitivity_error)


def parse_layout(text: str, source: str = "layout") -> Layout:
    """A layout from TOML text; raises :class:`ScenarioError` naming the file and the sensor."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: bad TOML: {exc}") from None
    unknown = sorted(set(doc) - {"noise", "gravity", "sensitivity_error", "sensor"})
    if unknown:
        raise ScenarioError(f"{source}: unknown key(s): {', '.join(unknown)}")
    raw = doc.get("sensor", [])
    if not isinstance(raw, list) or not 1 <= len(raw) <= 16:
        raise ScenarioError(f"{source}: needs 1 to 16 [[sensor]] tables")
    sensors = tuple(_sensor(s, source) for s in raw)
    if len({s.name for s in sensors}) != len(sensors):
        raise ScenarioError(f"{source}: sensor names must be unique")
    noise, err, grav = doc.get("noise", 0.02), doc.get("sensitivity_error", 0.0), doc.get("gravity", True)
    if not _number(noise) or not 0 <= noise <= 100 or not _number(err) or not 0 <= err < 0.5:
        raise ScenarioError(f"{source}: need 0 <= noise <= 100 (m/s²) and 0 <= sensitivity_error < 0.5")
    if not isinstance(grav, bool):
        raise ScenarioError(f"{source}: gravity must be true or false")
    return Layout(sensors, float(noise), grav, float(err))


def _sensor(s: Any, source: str) -> SensorSpec:
    from scipy.spatial.transform import Rotation

    if not isinstance(s, dict) or not isinstance(s.get("name"), str) or not re.fullmatch(r"[A-Za-z0-9_-]{1,64}",
                                                                                         s["name"]):
        raise ScenarioError(f"{source}: each [[sensor]] needs a name of 1-64 of A-Z a-z 0-9 _ -")
    where = f"{source}: sensor {s['name']!r}"
    unknown = sorted(set(s) - {"name", "position", "euler_deg", "sensitivity", "offset", "fault", "fault_onset_s"})
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s): {', '.join(unknown)}")
    vec: dict[str, tuple[float, float, float]] = {}
    lo, hi = SENSITIVITY_RANGE
    for key, default, unit, (vmin, vmax) in (
            ("position", None, f"m, within ±{MAX_POSITION_M:g}", (-MAX_POSITION_M, MAX_POSITION_M)),
            ("euler_deg", [0, 0, 0], "degrees", (-math.inf, math.inf)),
            ("sensitivity", [1, 1, 1], f"ratio, {lo:g} to {hi:g}", SENSITIVITY_RANGE),
            ("offset", [0, 0, 0], f"m/s², within ±{MAX_OFFSET:g}", (-MAX_OFFSET, MAX_OFFSET))):
        v = s.get(key, default)
        if not isinstance(v, list) or len(v) != 3 or not all(_number(x) and vmin <= x <= vmax for x in v):
            raise ScenarioError(f"{where}: {key} must be 3 numbers ({unit}), got {v!r}")
        vec[key] = (float(v[0]), float(v[1]), float(v[2]))
    fault, onset = s.get("fault", ""), s.get("fault_onset_s", 0.0)
    factor = fault.partition(":")[2] if isinstance(fault, str) and fault[:5] in ("gain:", "drift") else "0"
    if not isinstance(fault, str) or not FAULTS.fullmatch(fault) or abs(float(factor)) > MAX_FACTOR:
        raise ScenarioError(f"{where}: fault must be dead, missing, loose, flip:AXIS, swap:AXES, gain:G or "
                            f"drift:PER_MIN (G, PER_MIN within ±{MAX_FACTOR:g}), got {fault!r}")
    if not _number(onset) or onset < 0:
        raise ScenarioError(f"{where}: fault_onset_s must be a number >= 0 (s), got {onset!r}")
    rot = Rotation.from_euler("xyz", vec["euler_deg"], degrees=True).as_matrix()
    rows = tuple((float(r[0]), float(r[1]), float(r[2])) for r in rot)
    return SensorSpec(s["name"], vec["position"], vec["sensitivity"], rows, vec["offset"], fault, float(onset))


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def readings(layout: Layout, accel: np.ndarray, t: np.ndarray, rng: np.random.Generator,
             omega: float) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """What the sensors read while the centroid accelerates by ``accel`` (6, n) at times ``t`` (n,) s
    since the start: (names present, positions (N, 3), readings (N, 3, n) m/s²). ``omega``: the
    running speed, rad/s (for a loose sensor's rattle)."""
    names, positions, out = [], [], []
    g = np.array([0.0, GRAVITY if layout.gravity else 0.0, 0.0])[:, None]
    for s in layout.sensors:
        on = t >= s.fault_onset_s if s.fault else np.zeros(t.shape, bool)
        if s.fault == "missing" and on.all():
            continue
        a = design(np.array([s.position])) @ accel + g  # specific force in the screen's axes
        r = np.asarray(s.sensitivity)[:, None] * (np.asarray(s.rotation).T @ a) + np.asarray(s.offset)[:, None]
        r = np.where(on, _faulty(s.fault, r, t - s.fault_onset_s, rng, omega), r)
        names.append(s.name)
        positions.append(s.position)
        out.append(r + rng.normal(0.0, layout.noise, r.shape) if layout.noise > 0 else r)
    return tuple(names), np.array(positions).reshape(-1, 3), np.array(out).reshape(len(names), 3, t.size)


def _faulty(fault: str, r: np.ndarray, since: np.ndarray, rng: np.random.Generator, omega: float) -> np.ndarray:
    kind, _, arg = fault.partition(":")
    if kind == "dead":
        return np.zeros_like(r)
    if kind == "flip":
        r = r.copy()
        r[AXIS[arg]] *= -1
        return r
    if kind == "swap":
        i, j = AXIS[arg[0]], AXIS[arg[1]]
        r = r.copy()
        r[[i, j]] = r[[j, i]]
        return r
    if kind == "gain":
        return float(arg) * r
    if kind == "drift":
        return (1.0 + float(arg) * since / 60.0) * r
    if kind == "loose":  # lifts off its seat on every upstroke and lands with an impact
        dc = r.mean(axis=1, keepdims=True)
        rattle = 0.6 * np.maximum(r - dc, 0.0) + rng.normal(0.0, 2.0, r.shape) * (np.sin(omega * since) > 0.9)
        return r + rattle
    return r
