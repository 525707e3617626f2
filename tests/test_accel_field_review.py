"""Field review of the sensor check in the rigid band (issue 13): disturbances a plant has that the first field
test did not try, on AccelBlocks of the independent generator (:mod:`tests.accel_field_gen`) replayed from MCAP.

- a knock whose ringing straddles a verdict's boundary (spoils two verdicts, not one);
- a loose sensor on blocks shorter than a cycle of the speed (2560 Hz, 37 samples);
- a loose sensor, once left out, judged in the rigid band only (where it agrees);
- side-plate modes below 3x the speed (a mode at 2.5x);
- a sensor 2.5-3 % weak among six or eight: in doubt in every block, never named;
- a screen stopped after running (in doubt of its noise);
- a sensor 2 % weak of four corners (within the 2 % step, as it was: not named; B at 65 % read healthy).
"""

from __future__ import annotations

import pytest

from monitor.io.replay import replay
from monitor.physics.model import ScreenModel

from .accel_field_gen import Case, Fault, Sensor, accel_blocks, write_blocks, write_mcap
from .test_accel_field import B65, EIGHT, FOUR, SIX, T0

ONSET = 20.0
CYCLE_S = 2 * 3.141592653589793 / ScreenModel().params.omega_rad_s  # one cycle of the design speed
LOOSE = f"knock:30:{CYCLE_S!r}"  # a sensor that lifts off its seat and lands, 3 g, in every cycle
THREE = [Sensor("a", (2.2, 0.2, 1.5)), Sensor("b", (-2.2, 0.2, 1.5)), Sensor("c", (0.0, 0.3, -1.5))]

KNOCK_AT_BOUNDARY = {  # screen id -> (layout, rate, block, sensor): a 10 g knock every 7 s, 20 ms before a verdict ends
    "edge4": (FOUR, 1000.0, 100, "FE-left"), "edge6": (SIX, 1000.0, 100, "s_2"),
    "edge-long": (FOUR, 2000.0, 1000, "DE-right"),  # blocks of 0.5 s: two per verdict
}
LOOSE_CASES = {  # screen id -> (layout, rate, block)
    "loose3-short": (THREE, 2560.0, 37), "loose3": (THREE, 1000.0, 100), "loose4": (FOUR, 1000.0, 100),
}
WEAK = {"weak6": (SIX, "s_1", "gain:0.975"), "weak8": (EIGHT, "ch00", "gain:0.97")}  # id -> (layout, sensor, fault)
LOW_PLATE = {"plate25-gain": "gain:0.95", "plate25-flip": "flip:y"}  # FE-right; modes at 2.3-2.7x the speed


def _case(sid: str, sensors: list[Sensor], fs: float, n: int, faults: list[Fault], seed: int,
          health: dict | None = None) -> Case:
    return Case(sid, sensors, fs=fs, n=n, duration_s=50.0, t0=T0, faults=faults, seed=seed, health=dict(health or {}),
                seq0=11 ** 12 + seed)


def _cases() -> list[Case]:
    cases = []
    for k, (sid, (layout, fs, n, name)) in enumerate(KNOCK_AT_BOUNDARY.items()):
        for screen, health in (("h", None), ("b", B65)):
            cases.append(_case(f"{screen}-{sid}", layout, fs, n, [Fault(name, "knock:100:7", ONSET - 0.02)], 40 + k,
                               health))
    for k, (sid, (layout, fs, n)) in enumerate(LOOSE_CASES.items()):
        cases.append(_case(f"b-{sid}", layout, fs, n, [Fault(layout[0].name, LOOSE, ONSET)], 50 + k, B65))
    for k, (sid, kind) in enumerate(LOW_PLATE.items()):
        case = _case(f"b-{sid}", FOUR, 1000.0, 100, [Fault("FE-right", kind, ONSET)], 60 + k, B65)
        case.local, case.local_above, case.local_below = 2.0, 2.3, 2.7
        cases.append(case)
    for k, (sid, (layout, name, kind)) in enumerate(WEAK.items()):
        cases.append(_case(f"b-{sid}", layout, 1000.0, 100, [Fault(name, kind, ONSET)], 80 + k, B65))
    cases.append(_case("b-dense", FOUR, 1000.0, 100, [Fault("FE-left", "knock:100:1.3:12", ONSET - 5.0)], 95, B65))
    cases.append(_case("b-weak4-2", FOUR, 1000.0, 100, [Fault("FE-right", "gain:0.98", ONSET)], 90, B65))
    healthy = _case("h-plate25", FOUR, 1000.0, 100, [], 70)
    healthy.local, healthy.local_above, healthy.local_below = 2.0, 2.3, 2.7
    return [*cases, healthy]


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    return replay([write_mcap(tmp_path_factory.mktemp("review") / "review.mcap", _cases())])


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A healthy screen that runs for 30 s, then stands (2 % of the speed) for 20 s: one stream."""
    running = Case("stops", FOUR, fs=1000.0, n=100, duration_s=30.0, t0=T0, seed=71, seq0=1000)
    standing = Case("stops", FOUR, fs=1000.0, n=100, duration_s=20.0, t0=T0 + 30.0, seed=71, seq0=1300, speed=0.02)
    blocks = [*accel_blocks(running), *accel_blocks(standing)]
    return replay([write_blocks(tmp_path_factory.mktemp("stops") / "stops.mcap", "stops", blocks)])


def _alerts(result, sid: str, kind: str, active: bool | None = True) -> list:
    return [a for a in result.alerts if a.screen_id == sid and a.kind == kind and active in (None, a.active)]


def _hops(result, sid: str, after: float = 0.0) -> list:
    return [f for f in result.features if f.screen_id == sid and f.time > T0 + after]


@pytest.mark.parametrize("sid", list(KNOCK_AT_BOUNDARY))
@pytest.mark.parametrize("screen", ["h", "b"])
def test_a_knock_across_a_verdicts_boundary_names_no_sensor(field, sid, screen):
    """A knock spoils one verdict only when it strikes well inside it; 20 ms before its end its ringing spoils
    the next too, and two verdicts in a row named the sensor, every 7 s (raised, cleared, raised)."""
    got = f"{screen}-{sid}"
    assert _alerts(field, got, "sensor_fault", None) == []
    hops = _hops(field, got, ONSET)
    assert len(hops) >= 13  # every hop after the onset but the last: no restart
    assert all(str(f.state) == ("healthy" if screen == "h" else "faulty") for f in hops)


@pytest.mark.parametrize("sid", list(LOOSE_CASES))
def test_a_loose_sensor_is_named_once_and_stays_out_while_it_rattles(field, sid):
    """A loose sensor rattles in every cycle. Cut into a block's cycles, a block shorter than a cycle (37 samples
    at 2560 Hz) held a rattle in a quarter of its 'cycles' only, so the typical one showed none: a loose sensor of
    three stayed in and B at 65 % read healthy. Once out, it was judged in the rigid band only, where a rattle
    does not show: taken back after five verdicts, left out again two later, for as long as it rattled."""
    layout, _, _ = LOOSE_CASES[sid]
    got = f"b-{sid}"
    named = _alerts(field, got, "sensor_fault", None)
    assert [(a.location, a.active) for a in named] == [(layout[0].name, True)]
    assert "rattles" in named[0].message and named[0].time - (T0 + ONSET) <= 30.0
    assert all(str(f.state) != "healthy" for f in _hops(field, got))
    assert [a.location for a in field.alerts if a.screen_id == got and a.kind == "spring_fault"] == ["B"]


@pytest.mark.parametrize("sid", list(LOW_PLATE))
def test_side_plate_modes_at_2_5x_the_speed_do_not_hide_a_sensor_fault(field, sid):
    """Side-plate modes are the plate's own, wherever they lie: one at 2.5x the speed (40 Hz), inside a band
    judged below 3x, left every sensor missing the others' motion by 10 %: no fault was named, a 5 % weak sensor
    stayed in and B at 65 % read healthy at 100 %."""
    got = f"b-{sid}"
    assert {a.location for a in _alerts(field, got, "sensor_fault")} == {"FE-right"}
    assert all(str(f.state) != "healthy" for f in _hops(field, got))
    assert [a.location for a in field.alerts if a.screen_id == got and a.kind == "spring_fault"] == ["B"]


def test_side_plate_modes_at_2_5x_the_speed_leave_a_healthy_screen_healthy(field):
    assert [a.kind for a in field.alerts if a.screen_id == "h-plate25"] == []
    hops = _hops(field, "h-plate25")
    assert hops and all(str(f.state) == "healthy" for f in hops)


@pytest.mark.parametrize("sid", list(WEAK))
def test_a_sensor_a_few_per_cent_weak_among_many_is_named_not_left_in_doubt_for_good(field, sid):
    """One of eight sensors 3 % weak misfits the eight by 0.9 %; without each of the others the fit is as bad, so
    all of them were 'within the tie' (1 % of the best) and none was named, while every block was in doubt of it:
    the screen was unknown from then on, with no sensor alert to say why."""
    _, name, _ = WEAK[sid]
    got = f"b-{sid}"
    named = _alerts(field, got, "sensor_fault")
    assert {a.location for a in named} == {name} and min(a.time for a in named) - (T0 + ONSET) <= 30.0
    hops = _hops(field, got)
    assert all(str(f.state) != "healthy" for f in hops)
    assert all(str(f.state) == "faulty" for f in _hops(field, got, ONSET + 15.0))


def test_a_feed_end_corner_2_percent_weak_does_not_turn_b_at_65_percent_healthy(field):
    """With step_disagreement at 2 % (before), 2 % on a feed-end corner was not named and cancelled B's rocking."""
    assert all(str(f.state) != "healthy" for f in _hops(field, "b-weak4-2"))
    assert {a.location for a in field.alerts if a.screen_id == "b-weak4-2" and a.kind == "sensor_fault"} == {"FE-right"}


def test_the_cycles_a_rattle_is_judged_by_run_on_across_blocks():
    """Energies per cycle of the speed are the same whatever the blocks' lengths (37 samples, under a cycle)."""
    import numpy as np

    from monitor.dsp.fusion import Fusion

    rng = np.random.default_rng(3)
    pos, x = np.array([[1.0, 0.0, 1.0]]), rng.normal(0.0, 1.0, (1, 3, 37 * 40))
    whole, parts = Fusion(2560.0, 16.0), Fusion(2560.0, 16.0)
    one = whole.clean(("a",), pos, x, {}).hf["a"]
    cut = np.concatenate([parts.clean(("a",), pos, x[..., k:k + 37], {}).hf["a"] for k in range(0, x.shape[-1], 37)])
    assert one.size == cut.size == 37 * 40 // 160
    np.testing.assert_allclose(cut, one, rtol=1e-9)


def test_a_sensor_knocked_every_second_is_left_out_and_taken_back_once_the_knocks_stop(field):
    """10 g every 1.3 s spoils three verdicts in a row (README, Limits): left out, and back five verdicts after
    the last knock (27 s), once; B at 65 % stays found throughout."""
    named = [(a.location, a.active) for a in _alerts(field, "b-dense", "sensor_fault", None)]
    assert named == [("FE-left", True), ("FE-left", False)]
    assert _alerts(field, "b-dense", "sensor_fault", False)[0].time >= T0 + ONSET + 7.0
    assert all(str(f.state) == "faulty" for f in _hops(field, "b-dense"))


def test_a_screen_stopped_after_running_is_not_in_doubt_of_its_sensors(stopped):
    """Standing, the sensors read noise, which fits no rigid motion (85 %): every block was in doubt and the screen
    read "not diagnosed until the sensor check tells which sensor is wrong" for as long as it stood. Below
    min_motion nothing is judged, and nothing is in doubt either."""
    late = [f for f in stopped.features if f.time > T0 + 32.0]
    assert late and all("sensor check" not in f.reason for f in late)
    assert [a.kind for a in stopped.alerts] == []
