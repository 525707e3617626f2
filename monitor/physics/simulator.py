"""The simulated sensor: a :class:`Scenario` integrated by Newmark-β into CentroidBlocks.

Parameters (health, material mass) are held constant over segments of
``segment_s`` (0.1 s) and may change between them; the exciter's speed ramps
linearly during start-up with the force growing as ω² (eccentric masses). With
no ramp the screen starts in its harmonic steady state, i.e. already running.

>>> from monitor.physics.model import ScreenModel
>>> blocks = list(simulate(ScreenModel(), Scenario(duration_s=0.5, noise_um=0)))
>>> len(blocks), blocks[0].n, blocks[1].seq, round(blocks[1].t0 - blocks[0].t0, 6)
(5, 100, 1, 0.1)
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator

import numpy as np

from ..records import AccelBlock, Block, CentroidBlock
from .accelerometers import readings
from .asbuilt import AsBuiltModel, SensorErrors, draw
from .model import ScreenModel
from .newmark import State, Stepper
from .scenario import Scenario

__all__ = ["simulate", "simulate_fleet", "drive", "SUBSTEPS"]

SUBSTEPS = 4  # Newmark steps per output sample: amplitude error ~1e-4 at 1 kHz


def drive(sc: Scenario, omega0: float, amp: float, t: np.ndarray) -> np.ndarray:
    """Exciter input u(t) (force = Q̂·u): amp × (ω(t)/ω0)² × sin φ(t), t in s."""
    if sc.ramp_s > 0:
        r = np.minimum(t / sc.ramp_s, 1.0)
        phase = omega0 * np.where(t < sc.ramp_s, t * t / (2 * sc.ramp_s), t - sc.ramp_s / 2)
        return amp * r * r * np.sin(phase)
    if sc.speed_wander:
        ratio, drift = sc.speed_at(t)
        return amp * ratio**2 * np.sin(omega0 * (t + drift))
    return amp * np.sin(omega0 * t)


def simulate(model: ScreenModel, sc: Scenario, substeps: int = SUBSTEPS,
             segment_s: float = 0.1) -> Iterator[Block]:
    """Yield the scenario's blocks in order: CentroidBlocks (clean model plus white noise), or
    AccelBlocks of ``sc.accel``'s sensors (:mod:`monitor.physics.accelerometers`).

    With ``sc.as_built`` the screen is that seed's as-built screen
    (:mod:`monitor.physics.asbuilt`); its centroid channels carry gain errors and drift.
    """
    sensors = None
    if sc.as_built is not None:
        ab = draw(sc.as_built)
        model, sensors = AsBuiltModel(model.params, tolerances=ab), SensorErrors(ab, sc.seed)
    omega0 = 2 * math.pi * sc.drive_hz if sc.drive_hz else model.params.omega_rad_s
    rng = np.random.default_rng(sc.seed)
    layout = sc.accel.realised(sc.seed) if sc.accel is not None else None
    sigma = sc.noise_um * 1e-6
    seq, emitted = 0, 0
    for chunk in _motion(model, sc, omega0, substeps, segment_s, layout is not None):
        t = (emitted + np.arange(chunk.shape[1])) / sc.fs
        t0 = sc.t0 + emitted / sc.fs
        if layout is not None:
            names, pos, data = readings(layout, chunk[6:], t, rng, omega0)
            yield AccelBlock(sc.screen_id, seq, t0, sc.fs, names, pos, data)
        else:
            if sensors is not None:
                chunk = sensors.apply(chunk, t)
            if sigma > 0:
                chunk = chunk + rng.normal(0.0, sigma, chunk.shape)
            yield CentroidBlock(sc.screen_id, seq, t0, sc.fs, chunk)
        seq += 1
        emitted += chunk.shape[1]


def _motion(model: ScreenModel, sc: Scenario, omega0: float, substeps: int, segment_s: float,
            accel: bool) -> Iterator[np.ndarray]:
    """The clean motion in blocks of ``sc.block`` samples: q (6, n), or q and accelerations (12, n)."""
    amp = sc.force * (omega0 / model.params.omega_rad_s) ** 2  # eccentric force grows as ω²
    dt = 1.0 / (sc.fs * substeps)
    total = int(round(sc.duration_s * sc.fs))
    seg_n = max(1, int(round(segment_s * sc.fs)))
    qhat = model.force_vector()
    steppers: dict[tuple[tuple[float, ...], float], Stepper] = {}
    state = _initial_state(model, sc, omega0, amp)
    first = _stepper(steppers, model, sc.health_at(0.0), sc.mass_at(0.0), qhat, dt)
    x0 = np.concatenate([state.q, state.v])[None, :]
    a0 = first.acceleration(x0, drive(sc, omega0, amp, np.zeros(1)))[0]
    samples = [np.concatenate([state.q, a0]) if accel else state.q]  # sample 0 is the start state
    j = 0  # index of the sample the state belongs to
    while j + 1 < total or samples:
        n = min(seg_n, total - j - 1) if j + 1 < total else 0
        if n > 0:
            t_start = j / sc.fs
            stepper = _stepper(steppers, model, sc.health_at(t_start), sc.mass_at(t_start), qhat, dt)
            u = drive(sc, omega0, amp, t_start + dt * np.arange(n * substeps + 1))
            x, state = stepper.run(state, u, full=accel)
            x = x[substeps - 1 :: substeps]
            samples.extend(np.hstack([x[:, :6], stepper.acceleration(x, u[substeps::substeps])]) if accel else x)
            j += n
        while len(samples) >= sc.block or (samples and j + 1 >= total):
            yield np.array(samples[: sc.block]).T
            del samples[: sc.block]


def _stepper(cache: dict[tuple[tuple[float, ...], float], Stepper], model: ScreenModel, health: np.ndarray,
             mass: float, qhat: np.ndarray, dt: float) -> Stepper:
    """The Newmark step of these parameters, from ``cache`` when they were seen (at most 65 kept)."""
    key = (tuple(np.round(health, 9)), round(mass, 9))
    stepper = cache.get(key)
    if stepper is None:
        if len(cache) > 64:
            cache.clear()
        m = model.mass_matrix(mass)
        k = model.stiffness_matrix(health)
        stepper = cache[key] = Stepper(m, model.damping_matrix(m, k), k, qhat, dt)
    return stepper


def simulate_fleet(model: ScreenModel, scenarios: list[Scenario]) -> Iterator[Block]:
    """Blocks of several screens, merged in time order."""
    return heapq.merge(*(simulate(model, sc) for sc in scenarios), key=lambda b: b.t0)


def _initial_state(model: ScreenModel, sc: Scenario, omega0: float, amp: float) -> State:
    if sc.ramp_s > 0 or sc.from_rest:
        return State(q=np.zeros(6), v=np.zeros(6))
    y = model.harmonic(sc.health_at(0.0), sc.mass_at(0.0), omega0, amp)
    return State(q=y.real.copy(), v=(1j * omega0 * y).real.copy())
