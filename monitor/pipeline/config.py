"""The monitor's settings: one TOML file for the daemon, replay and tuning.

::

    [pipeline]
    window_s = 10.0          # analysis window, s of samples
    hop_s = 2.0              # one feature object per hop
    kalman_bandwidth_hz = 1.0
    baseline = "model"       # or "learn"
    commissioning_s = 300.0  # with baseline = "learn"

    [decision]
    fault_evidence = 30.0    # Δχ² needed to call a fault

    [alerts]
    warning = 0.90
    alarm = 0.70
    critical = 0.20
    on_delay_s = 5.0
    clear_delay_s = 10.0
    hysteresis = 0.03
    stale_after_s = 5.0

    [sensors]                # accelerometer input (AccelBlocks): DC removal, the sensor check
    max_disagreement = 0.10

    [mounting."*".feed-left] # per screen (or "*") and sensor: calibration and orientation
    sensitivity = [1.004, 0.998, 1.0]

    [screen]                 # overrides of Table 1 for another screen (monitor.physics.params)

>>> c = MonitorConfig.from_toml(MonitorConfig().to_toml())
>>> c == MonitorConfig()
True
"""

from __future__ import annotations

import logging
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Literal

from ..diagnosis.alerts import AlertSettings
from ..diagnosis.decision import DecisionSettings
from ..diagnosis.sensor_check import SensorSettings
from ..errors import ConfigError, ModelError
from ..user_files import read_user_text
from ..physics.model import ScreenModel
from ..physics.params import ScreenParams
from ..dsp.mounting import Mounting
from .mounting_config import mountings_of, mountings_to_toml, parse_mountings

log = logging.getLogger("monitor.config")
__all__ = ["MonitorConfig", "PipelineSettings", "DecisionSettings", "AlertSettings", "SensorSettings",
           "ScreenParams"]

MAX_WINDOW_S = 600.0  # the longest analysis window, s: beyond it a window's samples no longer fit in memory
MIN_COMMISSIONING_HOPS = 5  # steady windows commissioning needs at the least (one or two: a singular regression)
BANDWIDTH_RANGE_HZ = (0.01, 10.0)  # the resonator's: outside, no Kalman gain puts its -3 dB point there


@dataclass(frozen=True)
class PipelineSettings:
    window_s: float = 10.0
    hop_s: float = 2.0
    kalman_bandwidth_hz: float = 1.0
    segment_s: float = 0.1
    baseline: Literal["model", "learn"] = "model"
    commissioning_s: float = 300.0

    def __post_init__(self) -> None:
        for name in ("window_s", "hop_s", "kalman_bandwidth_hz", "segment_s", "commissioning_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"[pipeline] {name} must be a finite number, got {v!r}")
        lo, hi = BANDWIDTH_RANGE_HZ
        ranges = [("window_s", 1.0 <= self.window_s <= MAX_WINDOW_S, f"1 <= window_s <= {MAX_WINDOW_S:g}"),
                  ("hop_s", 0 < self.hop_s <= self.window_s, f"0 < hop_s <= window_s ({self.window_s:g})"),
                  ("kalman_bandwidth_hz", lo <= self.kalman_bandwidth_hz <= hi, f"{lo:g} <= kalman_bandwidth_hz <= {hi:g}"),
                  ("segment_s", 0 < self.segment_s <= self.window_s / 4,
                   f"0 < segment_s <= window_s / 4 ({self.window_s / 4:g})")]
        for name, ok, need in ranges:
            if not ok:
                raise ConfigError(f"[pipeline] need {need}, got {name} = {getattr(self, name)!r}")
        if self.baseline not in ("model", "learn"):
            raise ConfigError(f"[pipeline] baseline must be 'model' or 'learn', got {self.baseline!r}")
        # after the ranges, so that a hop_s out of range is named as such
        if not self.commissioning_s >= MIN_COMMISSIONING_HOPS * self.hop_s:  # the calibration's regression needs them
            raise ConfigError(f"[pipeline] commissioning_s must be at least {MIN_COMMISSIONING_HOPS} hops "
                              f"({MIN_COMMISSIONING_HOPS} x hop_s = {MIN_COMMISSIONING_HOPS * self.hop_s:g} s), "
                              f"got {self.commissioning_s!r}")


@dataclass(frozen=True)
class MonitorConfig:
    pipeline: PipelineSettings = field(default_factory=PipelineSettings)
    decision: DecisionSettings = field(default_factory=DecisionSettings)
    alerts: AlertSettings = field(default_factory=AlertSettings)
    screen: ScreenParams = field(default_factory=ScreenParams)
    sensors: SensorSettings = field(default_factory=SensorSettings)
    mounting: dict[str, dict[str, Mounting]] = field(default_factory=dict)  # screen or "*" -> sensor -> mounting

    def mountings_of(self, screen_id: str) -> dict[str, Mounting]:
        """One screen's accelerometer corrections (the ``"*"`` tables, then its own)."""
        return mountings_of(self.mounting, screen_id)

    @classmethod
    def from_toml(cls, text: str) -> "MonitorConfig":
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"bad TOML: {exc}") from None
        unknown = sorted(set(doc) - {"pipeline", "decision", "alerts", "screen", "sensors", "mounting"})
        if unknown:
            raise ConfigError(f"unknown section(s): {', '.join(unknown)}")
        flat = sorted(k for k, v in doc.items() if not isinstance(v, dict))
        if flat:
            raise ConfigError(f"{flat[0]} must be a [{flat[0]}] table, got {doc[flat[0]]!r}")
        base = cls()
        try:
            cfg = cls(pipeline=_merge(base.pipeline, doc.get("pipeline", {}), "pipeline"),
                      decision=_merge(base.decision, doc.get("decision", {}), "decision"),
                      alerts=_merge(base.alerts, doc.get("alerts", {}), "alerts"),
                      screen=base.screen.with_overrides(doc.get("screen", {})),
                      sensors=_merge(base.sensors, doc.get("sensors", {}), "sensors"),
                      mounting=parse_mountings(doc.get("mounting", {})))
        except (TypeError, ValueError) as exc:
            raise ConfigError(str(exc)) from None
        if "screen" in doc:  # a screen whose model cannot be built (no delta_m fits, an absurd motion) is refused
            try:  # here, naming the file, not by the first pipeline that builds it
                ScreenModel(cfg.screen)
            except ModelError as exc:
                raise ConfigError(f"[screen]: {exc}") from None
        return cfg

    @classmethod
    def load(cls, path: str | Path | None) -> "MonitorConfig":
        if path is None:
            return cls()
        text = read_user_text(path, f"settings file {path}", ConfigError)
        try:
            return cls.from_toml(text)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    def to_toml(self) -> str:
        """The settings as TOML (the screen table lists only what differs from Table 1)."""
        out = []
        for name in ("pipeline", "decision", "alerts", "sensors"):
            out.append(f"[{name}]")
            out += [f"{k} = {_toml_value(v)}" for k, v in asdict(getattr(self, name)).items()]
            out.append("")
        default = ScreenParams()
        diff = {f.name: getattr(self.screen, f.name) for f in fields(ScreenParams)
                if getattr(self.screen, f.name) != getattr(default, f.name)}
        if diff:
            out.append("[screen]")
            out += [f"{k} = {_toml_value(v)}" for k, v in diff.items()]
            out.append("")
        out += mountings_to_toml(self.mounting)
        return "\n".join(out) + "\n"


RETIRED = {("decision", "max_chi2_per_dof"): "max_misfit"}  # keys older files may hold: accepted, ignored


def _merge(obj: Any, values: dict[str, Any], section: str) -> Any:
    for (sec, key), instead in RETIRED.items():
        if sec == section and key in values:
            values = {k: v for k, v in values.items() if k != key}
            log.warning("[%s] %s is no longer used (see %s); ignored", section, key, instead)
    known = {f.name for f in fields(obj)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"unknown key(s) in [{section}]: {', '.join(unknown)}")
    typed = {}
    for k, v in values.items():
        want = type(getattr(obj, k))
        if want is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, want):
            raise ConfigError(f"[{section}] {k} must be {want.__name__}, got {v!r}")
        typed[k] = v
    return replace(obj, **typed)


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(float(v)) if isinstance(v, float) else repr(v)
