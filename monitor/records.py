"""The records the monitor reads and writes, as typed dataclasses.

- :class:`CentroidBlock`: samples of the six centroid DOF (the input; ``../shared/contract.md``);
- :class:`AccelBlock`: samples of accelerometers as mounted on the box (the other input);
- :class:`Features`: one analysis hop of one screen (``<prefix>/<id>/features``);
- :class:`Alert`: a raise, change or clear (``<prefix>/<id>/alerts``);
- :data:`Output`: what :meth:`monitor.Pipeline.update` returns, ``Features | Alert``.

>>> import numpy as np
>>> CentroidBlock("s1", 0, 100.0, 1000.0, np.zeros((6, 250))).t_end
100.25

:meth:`Features.from_dict` and :meth:`Alert.from_dict` read what ``to_dict`` wrote (a message as
published), raising ``ValueError`` for anything else:

>>> a = Alert("s1", 5.0, AlertKind.SPRING_FAULT, Level.ALARM, True, "B", Side.FEED, 0.6, "weak")
>>> Alert.from_dict(a.to_dict()) == a
True
>>> Alert.from_dict({**a.to_dict(), "level": "loud"})
Traceback (most recent call last):
...
ValueError: not an alert: 'loud' is not a valid Level
>>> Alert.from_dict({**a.to_dict(), "health": "high"})
Traceback (most recent call last):
...
ValueError: not an alert: health is 'high', not float | None
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, field, fields
from typing import Any, TypeAlias, TypeVar

import numpy as np

from .constants import AlertKind, BaselineSource, Level, Side, State, valid_screen_id


def _as_dict(record: Any) -> dict[str, Any]:
    """A record's fields as plain dicts and lists (what ``dataclasses.asdict`` gives, without its deep copy of
    every number and string: they are immutable)."""
    return {f.name: _plain(getattr(record, f.name)) for f in fields(record)}


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    return v

__all__ = ["CentroidBlock", "AccelBlock", "Block", "Features", "Alert", "Output"]

R = TypeVar("R", "Features", "Alert")
_HINTS: dict[type, dict[str, Any]] = {}  # Features, Alert: their field types
_ENUMS: dict[str, Any] = {"kind": AlertKind, "level": Level, "side": Side, "state": State, "baseline": BaselineSource}


def _from_dict(cls: type[R], d: Any, what: str) -> R:
    """``cls`` from its ``to_dict()``; unknown keys are ignored, every field's type checked (a view must
    not keep a number that is a string); ValueError names the fault."""
    try:
        values = {f.name: d[f.name] for f in fields(cls) if f.name in d}
        for name, enum in _ENUMS.items():
            if values.get(name) is not None:
                values[name] = enum(values[name])
        hints = _hints(cls)
        for name, value in values.items():
            if not _fits(value, hints[name]):
                raise ValueError(f"{name} is {value!r:.40}, not {getattr(hints[name], '__name__', hints[name])}")
        if not valid_screen_id(values.get("screen_id")):
            raise ValueError(f"screen_id {values.get('screen_id')!r:.80} is not a screen id")
        return cls(**values)
    except (TypeError, ValueError, KeyError) as exc:
        raise ValueError(f"not {what}: {exc}") from None


def _hints(cls: type) -> dict[str, Any]:
    """The field types of ``cls`` (evaluating them costs a third of a millisecond: once)."""
    hints = _HINTS.get(cls)
    if hints is None:
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


def _fits(value: Any, tp: Any) -> bool:
    """Whether a decoded JSON value is of field type ``tp`` (str, float, bool, an enum, X | None, dict, list)."""
    args = typing.get_args(tp)
    if type(None) in args:
        return value is None or any(_fits(value, a) for a in args if a is not type(None))
    origin = typing.get_origin(tp)
    if origin is dict:
        return isinstance(value, dict) and all(isinstance(k, str) and _fits(v, args[1]) for k, v in value.items())
    if origin is list:
        return isinstance(value, list) and all(_fits(v, args[0]) for v in value)
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, tp)


@dataclass
class CentroidBlock:
    """Samples of the six centroid DOF; sample i is at ``t0 + i/fs`` (s). data: (6, n), m and rad."""

    screen_id: str
    seq: int
    t0: float  # UNIX s of sample 0
    fs: float  # Hz
    data: np.ndarray

    @property
    def n(self) -> int:
        """Samples per channel."""
        return int(self.data.shape[1])

    @property
    def t_end(self) -> float:
        """Time just after the last sample (where the next block should start), s."""
        return self.t0 + self.n / self.fs


@dataclass
class AccelBlock:
    """Triaxial accelerometers sampled together; sample i is at ``t0 + i/fs`` (s).

    ``names``: one per sensor; ``positions``: (N, 3) m from the centroid at rest, screen axes;
    ``data``: (N, 3, n) m/s² along X, Y, Z as the sensors read them (gravity and offsets included).
    """

    screen_id: str
    seq: int
    t0: float  # UNIX s of sample 0
    fs: float  # Hz
    names: tuple[str, ...]
    positions: np.ndarray
    data: np.ndarray

    @property
    def n(self) -> int:
        """Samples per channel."""
        return int(self.data.shape[2])

    @property
    def t_end(self) -> float:
        """Time just after the last sample, s."""
        return self.t0 + self.n / self.fs


Block: TypeAlias = CentroidBlock | AccelBlock  # what a screen's sensors send


@dataclass
class Alert:
    """An alert as published and recorded (contract fields; ``time`` in UNIX s)."""

    screen_id: str
    time: float
    kind: AlertKind
    level: Level
    active: bool
    location: str | None  # group A..D, or the sensor's name for sensor_fault
    side: Side | None
    health: float | None  # 0..1
    message: str

    @property
    def slot(self) -> str:
        """What one raise and its clear are about: the kind, and for ``sensor_fault`` also the sensor."""
        return f"{self.kind}:{self.location}" if self.kind == AlertKind.SENSOR_FAULT else str(self.kind)

    def to_dict(self) -> dict[str, Any]:
        return _as_dict(self)

    @classmethod
    def from_dict(cls, d: Any) -> "Alert":
        return _from_dict(cls, d, "an alert")


@dataclass
class Features:
    """One analysis hop of one screen (published on ``<prefix>/<id>/features``)."""

    screen_id: str
    time: float  # UNIX s, end of the window
    state: State
    reason: str  # why unknown
    frequency_hz: float | None
    pp: dict[str, float]  # peak-to-peak of the six channels at the running frequency, m and rad
    phasor: dict[str, list[float]]  # complex amplitudes [re, im]: q(t) = Re(Z e^{iωt}), t from the window's end
    delta_theta_z_pp: float | None  # rad, θz_pp minus the healthy baseline
    slope_theta_x_theta_z: float | None  # long-axis slopes, θz on the horizontal axis
    slope_theta_y_theta_z: float | None
    location: str | None
    side: Side | None
    health: float | None  # model-based estimate
    health_sigma: float | None
    health_paper: float | None  # Eq. 13 (clipped to 0..1)
    location_paper: str | None  # the paper's sign rules
    mass_factor: float | None  # material mass, × nominal m2 (the fit's nuisance parameter)
    mass_factor_sigma: float | None
    force_scale: float | None  # exciting force, × nominal
    force_scale_sigma: float | None
    evidence: float | None  # Δχ² of the fault over healthy, this window, ÷ the Birge ratio (≥ 1) of the fit
    location_margin: float | None  # Δχ² of the runner-up group over the chosen one, recent windows
    noise_rms: dict[str, float]  # per-sample noise estimate of the six channels, m and rad
    baseline: BaselineSource  # model: the nominal Table 1 screen; learned: this screen's commissioning
    as_built_deviation: float | None = None  # fraction of the motion the nominal model does not explain
    misfit: float | None = None  # fraction of the motion the fit in use leaves unexplained, this window
    commissioning: str = ""  # commissioning's progress or refusal; "" when not commissioning
    sensors: dict[str, str] = field(default_factory=dict)  # accelerometers: name -> "ok" or why left out
    sensor_disagreement: dict[str, float] = field(default_factory=dict)  # name -> last relative RMS miss
    group_health: dict[str, float] = field(default_factory=dict)  # A..D -> each group's fitted health, this window

    def to_dict(self) -> dict[str, Any]:
        return _as_dict(self)

    @classmethod
    def from_dict(cls, d: Any) -> "Features":
        return _from_dict(cls, d, "features")


Output: TypeAlias = Features | Alert
