"""``evaluate`` on the accelerometer path: commissioned as-built screens set beside the centroid path and the
truth, and the miswirings that involve the Z axis (the screen hardly moves along Z)."""

import json
import subprocess
import sys

import pytest

from monitor.apps.evaluate import run_case
from monitor.apps.evaluate_accel import centroid_case, run_sensor_fault
from monitor.pipeline.config import MonitorConfig


def test_evaluate_as_built_accel_sets_both_paths_beside_the_truth():
    """``--as-built --accel``: the accelerometers are commissioned like the centroid sensors; the report gives
    how far apart the paths read and how far each reads from the case's true health."""
    done = subprocess.run([sys.executable, "-m", "monitor", "evaluate", "--as-built", "--quick", "--accel", "--json",
                           "--jobs", "2"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert r["commissioned"] == r["healthy_screens"] == 2 and r["healthy_alerts"] == 0
    assert r["same_location"] == r["accel_location"] == r["centroid_location"] == 1.0
    assert [row["health"] for row in r["rows"]] == [0.5, 0.85]
    for row in r["rows"]:
        assert row["accel_mae_pp"] < 3.0 and row["centroid_mae_pp"] < 3.0 and row["diff_max_pp"] < 3.0
    mild = r["rows"][1]
    assert mild["accel_mae_pp"] < 1.0 and mild["within_1pp"] == 1.0


@pytest.mark.parametrize("fault, sensor, group", [("swap:yz", "feed-left", None), ("swap:xz", "discharge-right", "B")])
def test_an_axis_swapped_with_z_is_named_and_the_diagnosis_goes_on(fault, sensor, group):
    got = run_sensor_fault(fault, (sensor,), group, duration_s=30.0)
    assert got.named_after_s is not None and got.named_after_s <= 5.0 and got.wrong_sensors == 0
    assert got.spring_alerts == (0 if group is None else 1)
    assert (got.state, got.location) == (("healthy", None) if group is None else ("faulty", "B"))


def test_a_z_axis_flipped_costs_the_diagnosis_under_a_point():
    """The screen moves in the X-Y plane: a corner sensor's Z reads only the rocking, a few per cent of its
    motion, so its sign flipped is below what the check can tell from the sensors' usual miss (today it is not
    named: README, Limits). No other sensor is blamed, and the B screen still reads within 1 pp of the centroid
    path."""
    got = run_sensor_fault("flip:z", ("feed-left",), "B", duration_s=30.0)
    centroid = run_case(centroid_case("B"), 30.0, MonitorConfig()).health
    assert got.wrong_sensors == 0 and got.spring_alerts == 1
    assert (got.state, got.location) == ("faulty", "B") and centroid is not None
    assert abs(got.health - centroid) <= 0.01
