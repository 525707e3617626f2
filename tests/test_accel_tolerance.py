"""``[sensors] sensitivity_tolerance`` (0.003 by default): the fit allows for what calibrated sensors' residual
sensitivity errors do to the fused motion (generalised least squares) where they are within it, through real MCAP
recordings and replay."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from monitor.diagnosis.estimator import FitRequest, ModelEstimator
from monitor.errors import ConfigError
from monitor.physics.accelerometers import default_layout
from monitor.physics.model import ScreenModel
from monitor.physics.rigid_body import design, fusion_matrix
from monitor.dsp.fusion_error import sensitivity_covariance
from monitor.pipeline.config import MonitorConfig

OFF = Path(__file__).resolve().parents[1] / "examples" / "tolerance-off.toml"

CORNER_POSITIONS = np.array([s.position for s in default_layout().sensors])
CORNERS = "sensitivity_error = 0.003\n" + "".join(  # the four corners as a layout file, calibrated to ±0.3 %
    f'[[sensor]]\nname = "{s.name}"\nposition = {list(s.position)}\n' for s in default_layout().sensors)


def _replayed(path, config=None) -> dict:
    given = ["--config", str(config)] if config else []
    argv = [sys.executable, "-m", "replay", str(path), "--json", "--quiet", *given]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    (summary,) = [r for r in map(json.loads, done.stdout.splitlines()) if r["type"] == "summary"]
    return summary


@pytest.mark.parametrize("fault", ["C:0.9", "C:0.5"])
def test_calibrated_corners_read_as_the_centroid_does_once_the_fit_allows_for_their_tolerance(tmp_path, fault):
    """The same screen (seed 3) recorded on both paths: four corner sensors within ±0.3 % per axis, and the
    centroid. With the setting 0 their errors make a rocking the fit takes for the springs' (the mild fault read
    healthy, the deep one 2.5 pp off); by default the accelerometers read the centroid path's verdict within
    1 pp."""
    layout = tmp_path / "corners.toml"
    layout.write_text(CORNERS)
    paths = {}
    for name, extra in (("centroid", []), ("accel", ["--accel", str(layout)])):
        paths[name] = tmp_path / f"{name}.mcap"
        done = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--fault", fault, "--seed", "3",
                               "--duration", "24", "--t0", "1765000000", "--out", str(paths[name]), *extra],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    centroid, plain, allowed = _replayed(paths["centroid"]), _replayed(paths["accel"], OFF), _replayed(paths["accel"])
    group = fault.split(":")[0]
    assert (centroid["state"], centroid["location"]) == (allowed["state"], allowed["location"]) == ("faulty", group)
    assert abs(allowed["health"] - centroid["health"]) <= 0.01
    assert plain["state"] != "faulty" or abs(plain["health"] - centroid["health"]) > 0.015


def test_the_fit_with_a_zero_covariance_is_the_plain_fit_and_a_request_carries_it():
    """Generalised least squares with nothing correlated is the weighted fit, to rounding; ``fit_many`` passes a
    request's covariance on (a request with one is fitted alone, the same numbers)."""
    m = ScreenModel()
    est = ModelEstimator(m)
    z = 0.9 * np.exp(0.3j) * m.harmonic({"C": 0.6}, 1.1)
    var = (1e-3 * np.abs(z)) ** 2 + 1e-16
    plain = est.fit(z, var, m.params.omega_rad_s)
    white = est.fit(z, var, m.params.omega_rad_s, cov=np.zeros((6, 6)))
    assert abs(white.health - plain.health) < 1e-9 and abs(white.mass_factor - plain.mass_factor) < 1e-9
    r = CORNER_POSITIONS
    cov = sensitivity_covariance(fusion_matrix(r), design(r), np.tile(np.eye(3), (4, 1, 1)), z, 0.003)
    one = est.fit(z, var, m.params.omega_rad_s, cov=cov)
    (many,) = est.fit_many([FitRequest(z, var, m.params.omega_rad_s, None, None, cov)])
    assert many is not None and many.health == one.health and one.group == "C"
    assert abs(one.health - 0.6) < 1e-3  # the exact motion: any weighting finds it


def test_a_tolerance_out_of_range_is_refused_naming_it():
    with pytest.raises(ConfigError, match="sensitivity_tolerance"):
        MonitorConfig.from_toml("[sensors]\nsensitivity_tolerance = 0.5\n")
    with pytest.raises(ConfigError, match="sensitivity_tolerance"):
        MonitorConfig.from_toml("[sensors]\nsensitivity_tolerance = -0.01\n")
    assert MonitorConfig.from_toml("[sensors]\nsensitivity_tolerance = 0.02\n").sensors.sensitivity_tolerance == 0.02
    assert MonitorConfig().sensors.sensitivity_tolerance == 0.003  # calibrated sensors, by default


@pytest.mark.parametrize("wrong", ['fault = "flip:z"', "euler_deg = [1.0, 0.0, 0.0]"])
def test_sensors_out_of_their_tolerance_get_the_plain_fit(tmp_path, wrong):
    """A Z axis flipped on a feed-end corner (not named by the sensor check), or a corner sensor turned 1° on
    its mounting and not told: the good sensors miss one rigid motion by far more than ±0.3 % allows, so the
    fit does not lean on them as if they were within it. Before the tolerance check the flip made B at 65 %
    read healthy."""
    layout, rec = tmp_path / "corners.toml", tmp_path / "accel.mcap"
    layout.write_text(CORNERS.replace('position = [2.2, 0.2, 1.5]\n', f'position = [2.2, 0.2, 1.5]\n{wrong}\n'))
    done = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--fault", "B:0.65", "--seed", "3",
                           "--duration", "24", "--t0", "1765000000", "--out", str(rec), "--accel", str(layout)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    plain, allowed = _replayed(rec, OFF), _replayed(rec)
    assert (allowed["state"], allowed["location"]) == (plain["state"], plain["location"]) == ("faulty", "B")
    assert abs(allowed["health"] - plain["health"]) < 0.002


def test_a_screens_status_says_whether_the_fit_allows_for_the_tolerance():
    """Within ±0.3 % (the default 0.003) the fit allows for it; at ±2 %, or with a Z axis flipped on a corner of a
    faulty screen, it does not; blocks of 0.7 s or 1.5 s are judged as 0.1 s ones are; with the setting 0 the
    field is null."""
    from dataclasses import replace

    from monitor.physics.scenario import Scenario
    from monitor.physics.simulator import simulate
    from monitor.pipeline.core import Pipeline

    cal = default_layout(sensitivity_error=0.003)
    flipped = replace(cal, sensors=(replace(cal.sensors[0], fault="flip:z"), *cal.sensors[1:]))
    cases = {"calibrated": (cal, {}, None), "uncalibrated": (default_layout(sensitivity_error=0.02), {}, None),
             "flipped": (flipped, {"fault_group": "B", "fault_health": 0.65}, None),
             "long": (cal, {"block": 700}, None), "longer": (cal, {"block": 1500}, None),
             "off": (cal, {}, MonitorConfig.from_toml(OFF.read_text()))}
    said = {}
    for name, (layout, extra, cfg) in cases.items():
        p = Pipeline(cfg)
        for b in simulate(p.model, Scenario(screen_id=name, duration_s=9, seed=1, accel=layout, **extra)):
            p.update(b)
        said[name] = p.status(name)["sensitivity_tolerance"]
    assert all(said[k].startswith("within it") for k in ("calibrated", "long", "longer")), said
    assert said["uncalibrated"].startswith("out of it") and said["flipped"].startswith("out of it"), said
    assert said["off"] is None
