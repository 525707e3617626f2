"""Accelerometer layouts other than the four corners, through real MCAP recordings and replay: six sensors
with two wrong at once, rotations not configured, three sensors with no redundancy, a loose one of three (its
rigid misfit too small to see: named by its rattle), a dropout on three."""

from dataclasses import replace
from pathlib import Path

import pytest

from monitor.apps.simulate import write_simulation
from monitor.io.replay import replay
from monitor.physics.accelerometers import Layout, parse_layout
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.pipeline.config import MonitorConfig
from monitor.pipeline.core import Pipeline
from monitor.records import Features

MODEL = ScreenModel()
T0 = 1765000000.0
ONSET = 5.0
LAYOUTS = Path(__file__).parent.parent / "examples" / "layouts"  # the README's (Other layouts)


def example(name: str) -> Layout:
    return parse_layout((LAYOUTS / name).read_text(), name)


SIX, THREE, TURNED = example("six.toml"), example("three.toml"), example("six-rotated.toml")  # mid-left, feed-right


def changed(layout: Layout, **by_name: dict) -> Layout:
    return replace(layout, sensors=tuple(replace(s, **by_name.get(s.name.replace("-", "_"), {}))
                                         for s in layout.sensors))


FLIPPED_Y = {"fault": "flip:y", "fault_onset_s": ONSET}


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """One recording of every case (30 s each, B at 65 % where named so), replayed once."""
    cases = {
        "cen-b": dict(fault_group="B", fault_health=0.65),  # the centroid path, for the health
        "two-h": dict(accel=changed(SIX, feed_left=FLIPPED_Y, discharge_right=FLIPPED_Y)),
        "two-b": dict(accel=changed(SIX, feed_left=FLIPPED_Y, discharge_right=FLIPPED_Y),
                      fault_group="B", fault_health=0.65),
        "turned": dict(accel=TURNED),
        "three-h": dict(accel=changed(THREE, feed_left={"fault": "flip:x", "fault_onset_s": ONSET})),
        "three-b": dict(accel=changed(THREE, feed_left={"fault": "flip:x", "fault_onset_s": ONSET}),
                        fault_group="B", fault_health=0.65),
        "missing3": dict(accel=changed(THREE, feed_left={"fault": "missing", "fault_onset_s": ONSET})),
        "loose-b": dict(accel=changed(THREE, feed_right={"fault": "loose", "fault_onset_s": ONSET}),
                        fault_group="B", fault_health=0.65),
        "loose-b-200": dict(accel=changed(THREE, feed_right={"fault": "loose", "fault_onset_s": ONSET}),
                            fault_group="B", fault_health=0.65, fs=200.0, block=20),  # the band moved down
    }
    out = tmp_path_factory.mktemp("layouts") / "layouts.mcap"
    write_simulation(MODEL, [Scenario(screen_id=sid, duration_s=30, seed=1, t0=T0, **kw)
                             for sid, kw in cases.items()], out)
    return replay([out])


def alerts(result, screen: str, kind: str) -> dict[str, float]:
    """Location -> time (s from the start) of each first active alert of that kind."""
    got: dict[str, float] = {}
    for a in result.alerts:
        if a.screen_id == screen and a.kind == kind and a.active:
            got.setdefault(a.location, a.time - T0)
    return got


@pytest.mark.parametrize("screen", ["two-h", "two-b"])
def test_two_sensors_wrong_at_once_on_six_are_both_named_and_b_still_found(replayed, screen):
    named = alerts(replayed, screen, "sensor_fault")
    assert set(named) == {"feed-left", "discharge-right"} and max(named.values()) <= ONSET + 30
    s = replayed.pipeline.summary(screen)
    if screen == "two-h":
        assert alerts(replayed, screen, "spring_fault") == {} and s["state"] == "healthy"
    else:
        assert (s["state"], s["location"]) == ("faulty", "B")
        assert abs(s["health"] - replayed.pipeline.summary("cen-b")["health"]) < 0.03


def test_two_rotations_not_configured_are_named_and_the_screen_still_judged(replayed):
    assert set(alerts(replayed, "turned", "sensor_fault")) == {"mid-left", "feed-right"}
    assert alerts(replayed, "turned", "spring_fault") == {}
    assert replayed.pipeline.summary("turned")["state"] == "healthy"


def test_the_example_mounting_settings_correct_the_two_rotated_sensors():
    p = Pipeline(MonitorConfig.load(LAYOUTS / "six-rotated-mounting.toml"))
    out = [o for b in simulate(p.model, Scenario(duration_s=20, seed=1, t0=T0, accel=TURNED)) for o in p.update(b)]
    assert not [o for o in out if getattr(o, "kind", None) in ("sensor_fault", "spring_fault")]
    latest = p.snapshot("s1").latest
    assert latest.state == "healthy" and len(latest.sensors) == 6 and set(latest.sensors.values()) == {"ok"}


@pytest.mark.parametrize("screen", ["three-h", "three-b"])
def test_three_sensors_that_disagree_leave_the_screen_unknown_with_the_reason_never_a_spring_fault(replayed, screen):
    named = alerts(replayed, screen, "sensor_fault")
    assert set(named) == {"feed-left", "feed-right", "discharge-left"} and max(named.values()) <= ONSET + 30
    assert not [t for t in alerts(replayed, screen, "spring_fault").values() if t > ONSET]
    late = [f for f in replayed.features if f.screen_id == screen and f.time > T0 + ONSET + 5]
    assert late and all(f.state == "unknown" and "six motions" in f.reason for f in late)
    msg = [a.message for a in replayed.alerts if a.screen_id == screen and a.kind == "sensor_fault"]
    assert all("cannot tell which" in m for m in msg)


@pytest.mark.parametrize("screen", ["loose-b", "loose-b-200"])
def test_a_loose_sensor_of_three_is_named_by_its_rattle_and_the_faulty_screen_not_called_healthy(replayed, screen):
    named = alerts(replayed, screen, "sensor_fault")
    assert list(named) == ["feed-right"] and named["feed-right"] <= ONSET + 30
    assert "rattles" in next(a.message for a in replayed.alerts if a.screen_id == screen and a.kind == "sensor_fault")
    late = [f for f in replayed.features if f.screen_id == screen and f.time > T0 + ONSET + 5]
    assert late and all(f.state == "unknown" and "six motions" in f.reason for f in late)


def test_a_sensor_gone_from_three_is_raised_at_alarm_once_as_the_screen_cannot_be_diagnosed(replayed):
    raised = [a for a in replayed.alerts if a.screen_id == "missing3" and a.kind == "sensor_fault"]
    assert [(a.location, a.level, a.active) for a in raised] == [("feed-left", "alarm", True)]
    assert "cannot be diagnosed" in raised[0].message and raised[0].time - T0 <= ONSET + 30
    assert replayed.snapshot("missing3").latest.state == "unknown"


def test_a_sensor_back_after_a_dropout_on_three_sensors_is_taken_back_and_the_screen_diagnosed():
    p = Pipeline()
    out = []
    for b in simulate(p.model, Scenario(duration_s=30, fault_group="B", fault_health=0.65, seed=1, t0=T0,
                                        accel=THREE)):
        if T0 + 5 <= b.t0 < T0 + 8:  # feed-left silent for 3 s
            keep = [k for k, n in enumerate(b.names) if n != "feed-left"]
            b = replace(b, names=tuple(b.names[k] for k in keep), positions=b.positions[keep], data=b.data[keep])
        out += p.update(b)
    sensor = [(a.location, a.active) for a in out if getattr(a, "kind", None) == "sensor_fault"]
    assert sensor[0] == ("feed-left", True) and sensor[-1] == ("feed-left", False)
    s = p.summary("s1")
    assert (s["state"], s["location"]) == ("faulty", "B") and p.snapshot("s1").latest.state == "faulty"


def test_evaluate_judges_a_layout_of_the_users_sensor_faults_on_its_own_sensors():
    """``evaluate --accel LAYOUT``'s sensor-fault runs on a layout not the corners: the faults go to the layout's
    own sensors in turn, and a B screen is set beside the centroid path's reading of the same screen."""
    from monitor.apps.evaluate import run_case
    from monitor.apps.evaluate_accel import centroid_case, run_sensor_fault, sensor_faults, without_faults

    tall = without_faults(example("tall.toml"))
    runs = sensor_faults(tall)
    names = [s.name for s in tall.sensors]
    assert {s for _, sensors, _ in runs for s in sensors} <= set(names)
    assert [sensors[0] for _, sensors, g in runs if g is None][: len(names)] == names  # each sensor in turn
    fault, sensors, _ = next(r for r in runs if r[0] == "flip:y" and r[2] == "B")
    got = run_sensor_fault(fault, sensors, "B", tall, duration_s=30.0)
    centroid = run_case(centroid_case("B"), 30.0, MonitorConfig()).health
    assert got.named_after_s is not None and got.named_after_s <= 5.0 and got.wrong_sensors == 0
    assert (got.state, got.location) == ("faulty", "B")
    assert centroid is not None and abs(got.health - centroid) <= 0.015


def test_evaluate_refuses_a_bad_layout_in_one_line(tmp_path):
    from tests.security_helpers import assert_one_line, cli

    bad = tmp_path / "lay.toml"
    bad.write_text('[[sensor]]\nname = "a"\nposition = [1, 0]\n')
    for given, words in ((bad, ("lay.toml",)), (tmp_path / "none.toml", ("none.toml",))):
        assert_one_line(cli("monitor", "evaluate", "--accel", str(given), "--quick"), *words)


def test_a_flip_no_rigid_fit_can_see_never_reads_a_faulty_screen_healthy():
    """On three sensors a Y axis flipped is a rigid motion too (three Y readings fix Y, θx and θz), so the check
    cannot see it. The fused Y fell to a third while X stayed: the first window holding a second of it was
    judged healthy on a B screen at 65 %, and the summary said healthy. A channel carrying the motion whose
    amplitude changes in the window makes it unsteady, whichever channel it is."""
    three = changed(THREE, discharge_left={"fault": "flip:y", "fault_onset_s": 15.0})
    p = Pipeline(MonitorConfig())
    sc = Scenario(screen_id="t", duration_s=40.0, fault_group="B", fault_health=0.65, seed=0, t0=T0, accel=three)
    hops = [o for b in simulate(MODEL, sc) for o in p.update(b) if isinstance(o, Features)]
    before = [f for f in hops if f.time < T0 + 15.0]
    assert before and all((str(f.state), f.location) == ("faulty", "B") for f in before)
    after = [f for f in hops if f.time >= T0 + 15.0]
    assert after and all(str(f.state) == "unknown" for f in after)
    assert (p.summary("t")["state"], p.summary("t")["location"]) == ("faulty", "B")
