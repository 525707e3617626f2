"""An AccelBlock generator written from the contract alone, for field-testing the accelerometer path.

Independent of the project's simulator and sensor code: the only thing taken from the project is
the screen model's steady six-DOF phasor (``ScreenModel.harmonic``). Each sensor at ``r`` reads
``a_c + α × r`` (a = −ω²·displacement), plus gravity (−9.81 m/s² on Y), a constant offset per
axis, white noise and a small rigid second and third harmonic of the exciter; faults are applied to
one sensor's readings from an onset. Blocks are contract dicts, written to MCAP with ``mcap``'s
own writer on ``screens/<id>/accel`` (json, by orjson: the same numbers as ``json`` writes, seven
times faster under cProfile; schema ``vibscreen.AccelBlock``); ``hostile_blocks`` makes
blocks the contract forbids out of a good one, each with the refusal the README names for it.

>>> layout = [Sensor("a", (1.0, 0.0, 1.0)), Sensor("b", (-1.0, 0.0, 1.0)), Sensor("c", (0.0, 0.5, -1.0))]
>>> blocks = list(accel_blocks(Case("s1", layout, fs=500.0, n=37, duration_s=0.2)))
>>> len(blocks), len(blocks[0]["sensors"]), len(blocks[0]["sensors"][0]["ay"])
(3, 3, 37)
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.writer import Writer

from monitor.physics.model import ScreenModel

__all__ = ["Sensor", "Fault", "Case", "accel_blocks", "write_mcap", "write_blocks", "hostile_blocks"]

GRAVITY = np.array([0.0, -9.81, 0.0])
WANDER_S = 30.0  # the period of the running speed's wander


@dataclass(frozen=True)
class Sensor:
    name: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Fault:
    """``kind``: dead_const | dead_zero | flip:<x|y|z> | swap:xy | removed | renamed | clip:<m/s²> | gain:<g> |
    drift:<per minute> | knock:<peak m/s²>:<every s>[:<for s>] (a rock striking near the sensor: a 2 ms
    half-sine on all three axes, then every so often; for so long, if given)."""

    sensor: str
    kind: str
    onset_s: float


@dataclass
class Case:
    screen_id: str
    sensors: list[Sensor]
    fs: float = 1000.0
    n: int = 100
    duration_s: float = 60.0
    health: dict[str, float] = field(default_factory=dict)
    faults: list[Fault] = field(default_factory=list)
    seed: int = 1
    noise: float = 0.02
    offset_max: float = 0.5
    speed: float = 1.0  # running speed as a fraction of the model's design speed
    dc: bool = True  # DC-coupled: gravity and offsets in the readings
    wander: float = 0.0  # the speed swings by ± this fraction, over a 30 s period
    local: float = 0.0  # m/s² RMS per axis of each sensor's own, non-rigid vibration (side-plate modes)
    local_above: float = 8.0  # the plate modes' lowest frequency, × the design speed
    local_below: float = 0.0  # ... and their highest (0: 0.4 fs)
    t0: float | None = None  # default: today's clock
    seq0: int = 4_000_000_123


def _phasors(case: Case) -> tuple[float, np.ndarray]:
    """(ω, the complex acceleration amplitudes of the six centroid DOF)."""
    model = ScreenModel()
    w0 = model.params.omega_rad_s
    w = w0 * case.speed
    z = model.harmonic(case.health or None, 1.0, w, case.speed ** 2)
    return w, -w * w * z


def _rigid(acc6: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(3, n) sensor acceleration from (6, n) centroid accelerations: a_c + α × r."""
    return acc6[:3] + np.cross(acc6[3:].T, r).T


def _faulted(a: np.ndarray, fault: Fault, t: np.ndarray, still: np.ndarray) -> np.ndarray:
    on = t >= fault.onset_s
    if not on.any():
        return a
    b = a.copy()
    if fault.kind == "dead_const":
        b[:, on] = still[:, None]
    elif fault.kind == "dead_zero":
        b[:, on] = 0.0
    elif fault.kind.startswith("flip:"):
        k = "xyz".index(fault.kind[-1])
        b[k, on] = -a[k, on]
    elif fault.kind == "swap:xy":
        b[0, on], b[1, on] = a[1, on], a[0, on]
    elif fault.kind.startswith("clip:"):
        lim = float(fault.kind.split(":")[1])
        b[:, on] = np.clip(a[:, on], -lim, lim)
    elif fault.kind.startswith("gain:"):
        b[:, on] = a[:, on] * float(fault.kind.split(":")[1])
    elif fault.kind.startswith("drift:"):
        rate = float(fault.kind.split(":")[1])
        b[:, on] = a[:, on] * (1.0 + rate * (t[on] - fault.onset_s) / 60.0)
    elif fault.kind.startswith("knock:"):
        peak, every, *until = map(float, fault.kind.split(":")[1:])
        since, width = (t - fault.onset_s) % every, max(0.002, 3 * (t[1] - t[0]))  # s: 2 samples or more
        on &= t < fault.onset_s + (until[0] if until else np.inf)
        pulse = np.where(on & (since < width), np.sin(np.pi * since / width), 0.0)
        b += peak * np.array([0.6, 1.0, 0.4])[:, None] * pulse[None, :]
    return b


def _plate_modes(rng: np.random.Generator, case: Case) -> np.ndarray:
    """(3, 3) per axis: three modes' frequencies (Hz, ``local_above`` × the speed to ``local_below`` × it or
    0.4 fs), amplitudes, phases."""
    f0 = ScreenModel().params.omega_rad_s / (2 * np.pi)
    lo = case.local_above * f0
    hi = case.local_below * f0 if case.local_below else max(0.4 * case.fs, lo + 0.5 * f0)
    f = rng.uniform(lo, hi, (3, 3))
    return np.stack([f, np.full((3, 3), case.local * np.sqrt(2.0 / 3.0)), rng.uniform(0, 2 * np.pi, (3, 3))])


def _local(modes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(3, n) m/s²: one sensor's plate modes at sample times ``t``."""
    f, amp, ph = modes
    return np.sum(amp[..., None] * np.sin(2 * np.pi * f[..., None] * t + ph[..., None]), axis=1)


def accel_blocks(case: Case) -> Iterator[dict[str, Any]]:
    """The case's AccelBlocks (contract dicts), in time order."""
    rng = np.random.default_rng(case.seed)
    w, amp = _phasors(case)
    h2 = 0.02 * np.abs(amp[:3]) * np.exp(1j * rng.uniform(0, 2 * np.pi, 3))
    h3 = 0.01 * np.abs(amp[:3]) * np.exp(1j * rng.uniform(0, 2 * np.pi, 3))
    offsets = {s.name: rng.uniform(-case.offset_max, case.offset_max, 3) for s in case.sensors}
    modes = {s.name: _plate_modes(rng, case) for s in case.sensors}
    t_start = float(np.floor(time.time())) if case.t0 is None else case.t0
    faults = {f.sensor: f for f in case.faults}
    for k in range(int(round(case.duration_s * case.fs / case.n))):
        t = (k * case.n + np.arange(case.n)) / case.fs
        e = np.exp(1j * w * (t + case.wander * WANDER_S / (2 * np.pi) * (1 - np.cos(2 * np.pi * t / WANDER_S))))
        acc6 = np.real(amp[:, None] * e[None, :])
        acc6[:3] += np.real(h2[:, None] * e[None, :] ** 2 + h3[:, None] * e[None, :] ** 3)
        sensors = []
        for s in case.sensors:
            f = faults.get(s.name)
            if f is not None and f.kind == "removed" and t[0] >= f.onset_s:
                continue
            still = GRAVITY + offsets[s.name] if case.dc else np.zeros(3)
            a = _rigid(acc6, np.asarray(s.position)) + still[:, None] + rng.normal(0, case.noise, (3, case.n))
            if case.local:
                a += _local(modes[s.name], t)
            if f is not None:
                a = _faulted(a, f, t, still)
            renamed = f is not None and f.kind == "renamed" and t[0] >= f.onset_s
            sensors.append({"name": s.name + "-new" if renamed else s.name, "position": list(s.position),
                            "ax": a[0].tolist(), "ay": a[1].tolist(), "az": a[2].tolist()})
        sensors = [sensors[i] for i in rng.permutation(len(sensors))]  # the order changes from block to block
        yield {"screen_id": case.screen_id, "seq": case.seq0 + k, "t0": t_start + k * case.n / case.fs,
               "fs": case.fs, "sensors": sensors}


def write_mcap(path: Path, cases: list[Case]) -> Path:
    """The cases' blocks in one MCAP, one ``screens/<id>/accel`` json channel per screen, time order."""
    streams = [(c.screen_id, accel_blocks(c)) for c in cases]
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        schema = w.register_schema("vibscreen.AccelBlock", "jsonschema", json.dumps({"type": "object"}).encode())
        chans = {sid: w.register_channel(f"screens/{sid}/accel", "json", schema) for sid, _ in streams}
        pending = [(sid, next(it, None), it) for sid, it in streams]
        while any(b is not None for _, b, _ in pending):
            i = min((j for j, p in enumerate(pending) if p[1] is not None), key=lambda j: pending[j][1]["t0"])
            sid, block, it = pending[i]
            ns = int(round(block["t0"] * 1e9))
            w.add_message(chans[sid], log_time=ns, publish_time=ns, data=orjson.dumps(block),
                          sequence=block["seq"] % 2 ** 32)
            pending[i] = (sid, next(it, None), it)
        w.finish()
    return path


def write_blocks(path: Path, sid: str, blocks: Iterable[dict[str, Any]]) -> Path:
    """One screen's ``blocks`` (contract dicts, maybe edited) as an MCAP on ``screens/<sid>/accel``."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        schema = w.register_schema("vibscreen.AccelBlock", "jsonschema", b'{"type": "object"}')
        chan = w.register_channel(f"screens/{sid}/accel", "json", schema)
        for b in blocks:
            ns = int(round(b["t0"] * 1e9))
            w.add_message(chan, log_time=ns, publish_time=ns, data=orjson.dumps(b))
        w.finish()
    return path


def hostile_blocks(good: dict[str, Any]) -> dict[str, tuple[str, str]]:
    """name -> (payload, the refusal expected); each from one good block."""
    def edit(fn: Callable[[dict[str, Any]], Any]) -> str:
        b = copy.deepcopy(good)
        fn(b)
        return json.dumps(b)

    s = good["sensors"]
    return {
        "nan": (edit(lambda b: b["sensors"][0]["ay"].__setitem__(5, float("nan"))), "bad_json"),
        "null": (edit(lambda b: b["sensors"][0]["ay"].__setitem__(5, None)), "non_finite"),
        "unequal": (edit(lambda b: b["sensors"][1].__setitem__("az", s[1]["az"][:-1])), "bad_length"),
        "duplicate": (edit(lambda b: b["sensors"][1].__setitem__("name", s[0]["name"])), "bad_sensors"),
        "seventeen": (edit(lambda b: b.__setitem__("sensors", [dict(s[0], name=f"x{i}", position=[0.1 * i, 0, 1])
                                                              for i in range(17)])), "bad_sensors"),
        "name65": (edit(lambda b: b["sensors"][3].__setitem__("name", "n" * 65)), "bad_sensors"),
        "huge": (edit(lambda b: b["sensors"][0]["ax"].__setitem__(0, 1e12)), "bad_value"),
    }
