"""Each sensor's usual miss (:mod:`monitor.diagnosis.sensor_usual`) learned from a bad start.

A screen started from rest has its first verdicts while the motion is small: its sensors miss the
others' rigid motion by several per cent, then by about one. The usual miss must come down with them,
or a sensor that loses 5 % of its gain after the start-up is never named (the step rule held off for
as long as the slow average takes to forget the start).
"""

from __future__ import annotations

import dataclasses

from monitor.diagnosis.sensor_usual import Usual
from monitor.physics.accelerometers import default_layout
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline.core import Pipeline
from monitor.records import Alert


def test_the_usual_miss_comes_down_from_a_bad_start_within_a_few_verdicts() -> None:
    u = Usual(step=0.02, alpha=1.0 / 300.0)
    u.learn({"a": 0.06}, 0.027)  # the first verdict, in the start-up ramp
    for _ in range(20):
        u.learn({"a": 0.012}, 0.004)
    assert u.limit(["a"], 0.10) < 0.012 + 0.02 + 0.005
    assert u.fit is not None and u.fit < 0.004 + 0.005
    for _ in range(20):  # a miss that goes up again (within the step) is learned slowly, as before
        u.learn({"a": 0.03}, 0.004)
    assert u.sensors["a"] < 0.015


def test_a_gain_loss_after_a_start_from_rest_is_named() -> None:
    """Started from rest (a 10 s ramp), ±2 % sensors; feed-left loses 5 % of its gain at 30 s: named by 60 s."""
    layout = default_layout(sensitivity_error=0.02)
    lossy = dataclasses.replace(layout.sensors[0], fault="gain:0.95", fault_onset_s=30.0)
    layout = dataclasses.replace(layout, sensors=(lossy, *layout.sensors[1:]))
    p = Pipeline()
    sc = Scenario(duration_s=60.0, seed=3, accel=layout, ramp_s=10.0)
    named = {o.location for b in simulate(p.model, sc) for o in p.update(b)
             if isinstance(o, Alert) and o.kind.value == "sensor_fault" and o.active}
    assert "feed-left" in named, named
