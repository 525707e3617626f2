"""Clipping (:mod:`monitor.diagnosis.sensor_clipping`) against what is not clipping: a coarse ADC's steps.

A healthy screen's accelerometers read through an ADC whose step is 0.05 m/s² repeat the extreme value
of their quiet axis (and the peaks of the others) sample after sample: no flat top, no sensor named.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from monitor.diagnosis.sensor_clipping import PIN_SHARE, clipping, pinned
from monitor.physics.model import ScreenModel
from monitor.physics.accelerometers import default_layout
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline.core import Pipeline
from monitor.records import Alert

STEP = 0.05  # m/s²: a coarse ADC's step
MODEL = ScreenModel()


def _quantised(x: np.ndarray) -> np.ndarray:
    return np.round(x / STEP) * STEP


def test_coarse_steps_are_not_flat_tops() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(2000) / 1000.0
    big = 30.0 * np.sin(2 * np.pi * 15.3 * t)
    quiet = 0.3 * np.sin(2 * np.pi * 15.3 * t + 0.4) + rng.normal(0.0, 0.02, t.size)
    sensor = np.stack([big, quiet, 9.81 + 0.5 * big])
    clipped = np.stack([np.clip(big, -25.0, 25.0), quiet, 9.81 + 0.5 * big])
    counts = pinned(_quantised(np.stack([sensor, clipped])))
    assert counts[0] < 0.05 * t.size  # steps, not a rail
    assert counts[1] > 0.2 * t.size  # a rail, quantised or not
    assert clipping(dict(zip("ab", counts.tolist())), t.size)[0] == "b"  # type: ignore[index]
    assert clipping({"a": int(counts[0])}, t.size) is None


@pytest.mark.parametrize("step", [0.01, 0.05, 0.1, 0.3])
@pytest.mark.parametrize("fs,n", [(1000.0, 100), (500.0, 37)])
def test_a_coarse_adcs_steps_pin_no_sensor_and_a_rail_still_shows(step: float, fs: float, n: int) -> None:
    """The simulator's four sensors for 4 s, read through an ADC of ``step`` m/s²; clipped at ±25 m/s²."""
    blocks = list(simulate(MODEL, Scenario(duration_s=4.0, seed=3, fs=fs, block=n,
                                           accel=default_layout(sensitivity_error=0.02))))[5:]
    samples = sum(b.n for b in blocks)
    steps = sum(pinned(np.round(b.data / step) * step) for b in blocks) / samples
    rails = sum(pinned(np.round(np.clip(b.data, -25.0, 25.0) / step) * step) for b in blocks) / samples
    assert steps.max() < PIN_SHARE, steps.tolist()
    assert rails.min() > PIN_SHARE, rails.tolist()


def test_a_healthy_screen_through_a_coarse_adc_is_not_clipping() -> None:
    p = Pipeline()
    sc = Scenario(duration_s=12.0, seed=3, accel=default_layout(sensitivity_error=0.02))
    faults = []
    for b in simulate(p.model, sc):
        out = p.update(dataclasses.replace(b, data=_quantised(b.data)))
        faults += [o.message for o in out if isinstance(o, Alert) and o.active and o.kind.value == "sensor_fault"]
    assert faults == []


def test_a_sensor_that_dies_is_not_clipping() -> None:
    """Its reading goes to zero (or any one value) and stays: a flat run to the block's end is no rail."""
    t = np.arange(1000) / 1000.0
    x = np.stack([20.0 * np.sin(2 * np.pi * 15.3 * t), 9.81 + np.sin(2 * np.pi * 15.3 * t), 0.1 * np.cos(t)])
    dying = np.where(t < 0.7, x, 0.0)
    assert pinned(np.stack([x, dying])).tolist() == [0, 0]
    assert clipping(dict(zip("ab", pinned(np.stack([x, dying])).tolist())), t.size) is None
