"""What a simulated screen does over time: its fault, load, force, speed and noise.

A :class:`Scenario` is pure description (the ground truth of a recording). Its
``health_at``/``mass_at`` give the state at a time since the start (s).

>>> s = Scenario(fault_group="B", fault_health=0.65, onset_s=20.0)
>>> s.health_at(10.0).tolist(), s.health_at(25.0).tolist()
([1.0, 1.0, 1.0, 1.0], [1.0, 0.65, 1.0, 1.0])
>>> Scenario(fault_group="C", fault_health=0.5, degrade=(10.0, 30.0)).health_at(20.0)[2].item()
0.75
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from functools import cached_property

import numpy as np

from ..constants import GROUPS
from ..errors import ScenarioError
from .accelerometers import Layout

__all__ = ["Scenario", "DEFAULT_NOISE_UM"]

FS_RANGE = (50.0, 100_000.0)  # Hz: the contract's accepted rates (monitor.io.contract.FS_RANGE)
T0_RANGE = (946684800.0, 4102444800.0)  # the contract's t0: 2000-01-01 .. 2100-01-01
MAX_DURATION_S = 86400.0  # one day
_INTS = {"block": int, "seed": int, "as_built": int}
_OPTIONAL = {"clear_s", "drive_hz", "as_built"}
DEFAULT_NOISE_UM = 10.0  # µm RMS on x, y, z and µrad RMS on θx, θy, θz, per sample


@dataclass(frozen=True)
class Scenario:
    """Ground truth of one simulated screen. Times are seconds since the start."""

    screen_id: str = "s1"
    duration_s: float = 60.0
    fs: float = 1000.0
    block: int = 100  # samples per CentroidBlock
    seed: int = 0
    fault_group: str | None = None
    fault_health: float = 1.0
    onset_s: float = 0.0  # a step fault appears here...
    degrade: tuple[float, float] | None = None  # ...or health falls linearly over (start, end)
    clear_s: float | None = None  # the fault is repaired here (health back to 1)
    mass: float = 1.0  # material-mass factor μ (× m2)
    load_drift: float = 0.0  # amplitude of slow random load variation (fraction of m2)
    force: float = 1.0  # exciting-force factor
    drive_hz: float | None = None  # exciter frequency; None: the screen's nominal
    ramp_s: float = 0.0  # start-up: speed ramps from 0 over this time
    from_rest: bool = False  # start at rest (implied by a ramp) instead of in the steady state
    noise_um: float = DEFAULT_NOISE_UM
    t0: float = 1765000000.0  # UNIX time of the first sample
    as_built: int | None = None  # seed of an as-built screen's tolerances (physics.asbuilt); None: the drawing
    speed_wander: float = 0.0  # slow random exciter-speed variation, fraction of the drive speed
    accel: Layout | None = None  # accelerometers as mounted: AccelBlocks instead of CentroidBlocks

    def __post_init__(self) -> None:
        self._check_types()
        if not (0 < self.duration_s <= MAX_DURATION_S and FS_RANGE[0] <= self.fs <= FS_RANGE[1]):
            raise ScenarioError(f"duration_s must be in (0, {MAX_DURATION_S:g}] and fs in "
                                f"{FS_RANGE[0]:g}..{FS_RANGE[1]:g} Hz, got {self.duration_s!r}, {self.fs!r}")
        if not T0_RANGE[0] <= self.t0 <= T0_RANGE[1] - self.duration_s:
            raise ScenarioError(f"t0 must be UNIX time in {T0_RANGE[0]:.0f}..{T0_RANGE[1]:.0f} (2000..2100), "
                                f"got {self.t0!r}")
        if self.seed < 0:
            raise ScenarioError(f"seed must be >= 0, got {self.seed}")
        if self.drive_hz is not None and self.drive_hz <= 0:
            raise ScenarioError(f"drive_hz must be > 0, got {self.drive_hz!r}")
        if not (self.mass <= 10 and self.force <= 10 and 0 <= self.load_drift < 1):
            raise ScenarioError(f"need mass <= 10, force <= 10 and load_drift in [0, 1), got mass {self.mass!r}, "
                                f"force {self.force!r}, load_drift {self.load_drift!r}")
        if self.fault_group is not None and self.fault_group not in GROUPS:
            raise ScenarioError(f"fault group must be one of A, B, C, D, got {self.fault_group!r}")
        if not 0.0 < self.fault_health <= 1.0:
            raise ScenarioError(f"fault health must be in (0, 1], got {self.fault_health}")
        if self.duration_s <= 0 or self.fs <= 0 or self.block < 1 or self.block > 10000:
            raise ScenarioError("duration and fs must be > 0 and block in 1..10000")
        if self.degrade is not None and not 0 <= self.degrade[0] < self.degrade[1]:
            raise ScenarioError(f"degrade needs 0 <= start < end, got {self.degrade}")
        if self.mass * (1 - self.load_drift) < 0 or self.force <= 0 or self.noise_um < 0 or self.ramp_s < 0:
            raise ScenarioError("mass, force, noise and ramp must be non-negative (force > 0)")
        if not 0 <= self.speed_wander < 0.05:
            raise ScenarioError(f"speed wander must be in [0, 0.05), got {self.speed_wander}")
        if self.as_built is not None and not 0 <= self.as_built < 2**32:
            raise ScenarioError(f"as-built seed must be in 0..2^32-1, got {self.as_built}")

    def _check_types(self) -> None:
        """Every number finite and of the right type (fleet files can hold anything)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("fault_group", "degrade", "accel") or (v is None and f.name in _OPTIONAL):
                continue
            want = _INTS.get(f.name)
            if want is not None:
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ScenarioError(f"{f.name} must be an integer, got {v!r}")
            elif f.name == "screen_id":
                if not isinstance(v, str):
                    raise ScenarioError(f"screen_id must be a string, got {v!r}")
            elif f.name == "from_rest":
                if not isinstance(v, bool):
                    raise ScenarioError(f"from_rest must be true or false, got {v!r}")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"{f.name} must be a finite number, got {v!r}")
        if self.degrade is not None and not all(isinstance(x, (int, float)) and math.isfinite(x)
                                                for x in self.degrade):
            raise ScenarioError(f"degrade must be two finite times, got {self.degrade!r}")

    def health_at(self, t: float) -> np.ndarray:
        """Health of groups A..D at ``t`` seconds since the start."""
        h = np.ones(4)
        if self.fault_group is None or (self.clear_s is not None and t >= self.clear_s):
            return h
        target = self.fault_health
        if self.degrade is not None:
            a, b = self.degrade
            frac = min(max((t - a) / (b - a), 0.0), 1.0)
            value = 1.0 + frac * (target - 1.0)
        else:
            value = target if t >= self.onset_s else 1.0
        h[GROUPS.index(self.fault_group)] = value
        return h

    def mass_at(self, t: float) -> float:
        """Material-mass factor at ``t``: nominal × (1 + slow drift within ±load_drift)."""
        if self.load_drift == 0:
            return self.mass
        periods, phases = self._drift_waves
        wave = float(np.sin(2 * math.pi * t / periods + phases).sum()) / len(periods)
        return self.mass * (1.0 + self.load_drift * wave)

    def speed_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ω(t)/ω0, ∫(ω/ω0 − 1)dt in s) of the speed wander at times ``t`` (s); (1, 0) without one."""
        t = np.asarray(t, float)
        if self.speed_wander == 0:
            return np.ones_like(t), np.zeros_like(t)
        rng = np.random.default_rng([self.seed, 104729])
        periods, phases = rng.uniform(8.0, 60.0, 3), rng.uniform(0, 2 * math.pi, 3)
        arg = 2 * math.pi * t[..., None] / periods + phases
        ratio = 1.0 + self.speed_wander * np.sin(arg).mean(axis=-1)
        integral = self.speed_wander * (-(periods / (2 * math.pi)) * (np.cos(arg) - np.cos(phases))).mean(axis=-1)
        return ratio, integral

    @cached_property
    def _drift_waves(self) -> tuple[np.ndarray, np.ndarray]:
        """Periods (20-120 s) and phases of the four sines of the load drift, from the seed."""
        rng = np.random.default_rng([self.seed, 7919])
        return rng.uniform(20.0, 120.0, 4), rng.uniform(0, 2 * math.pi, 4)

    def metadata(self) -> dict[str, str]:
        """The ground truth as an MCAP ``scenario`` metadata record (string values)."""
        d = asdict(self)
        out = {k: ("" if v is None else str(v)) for k, v in d.items() if k not in ("degrade", "accel")}
        out["health"] = str(self.fault_health)
        out["fault_group"] = self.fault_group or ""
        if self.as_built is not None:  # what this as-built screen differs by from its drawing
            from .asbuilt import draw

            out["as_built_truth"] = json.dumps(draw(self.as_built).to_dict())
        if self.accel is not None:  # the sensors as simulated: sensitivities drawn, faults
            out["accel_truth"] = json.dumps(self.accel.realised(self.seed).to_dict())
        if self.degrade is not None:
            out["degrade_start_s"], out["degrade_end_s"] = (str(v) for v in self.degrade)
            out["onset_s"] = str(self.degrade[0])
        return out
