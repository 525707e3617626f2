"""Field test of the accelerometer path (issue 13) on AccelBlocks written independently of the simulator.

The blocks come from :mod:`tests.accel_field_gen` (the contract and the model's phasor only), in
layouts, rates, block lengths, names and orders of its own, written to MCAP with ``mcap``'s writer
and read back by replay; one case goes over real Zenoh to a ``monitor run`` subprocess on loopback,
with hostile blocks among the good ones. What the issue asks: a faulty sensor named in a
``sensor_fault`` alert within 30 s of the onset and no other sensor named; no ``spring_fault`` on a
healthy screen; B at 65 % found at B; too few good sensors: ``unknown`` with that reason.
"""

from __future__ import annotations

import json
import time

import pytest
import zenoh

from monitor.io.replay import replay
from monitor.pipeline.config import MonitorConfig

from .accel_field_gen import Case, Fault, Sensor, accel_blocks, hostile_blocks, write_blocks, write_mcap
from .zenoh_helpers import Collector, client, daemon, wait_until

T0 = 1797300000.0  # 2026-12-15, the day these cases were written
ONSET = 20.0
B65 = {"B": 0.65}

FOUR = [Sensor("DE-left", (-1.9, 0.35, 1.25)), Sensor("DE-right", (-1.9, 0.35, -1.25)),
        Sensor("FE-left", (2.4, 0.1, 1.25)), Sensor("FE-right", (2.4, 0.1, -1.25))]
FIVE = [Sensor("L1", (2.0, 0.3, 1.3)), Sensor("L2", (0.0, 0.3, 1.3)), Sensor("L3", (-2.0, 0.3, 1.3)),
        Sensor("R1", (1.5, 0.6, -1.3)), Sensor("R2", (-1.5, -0.2, -1.3))]  # L1-L3 on one line
SIX = [Sensor("s_1", (2.1, 0.8, 1.4)), Sensor("s_2", (2.1, -0.4, -1.4)), Sensor("s_3", (0.1, 0.9, 1.4)),
       Sensor("s_4", (0.0, -0.5, -1.4)), Sensor("s_5", (-2.3, 0.7, 1.4)), Sensor("s_6", (-2.3, -0.3, -1.4))]
EIGHT = [Sensor(f"ch{i:02d}", p) for i, p in enumerate([(2.5, 0.2, 1.5), (2.5, 0.2, -1.5), (-2.5, 0.2, 1.5),
         (-2.5, 0.2, -1.5), (0.8, 1.0, 1.5), (-0.8, 1.0, -1.5), (1.2, -0.6, -1.5), (-1.2, -0.6, 1.5)])]

RATES = [(1000.0, 100), (2560.0, 256), (500.0, 37), (2000.0, 1000)]


def _case(sid: str, sensors: list[Sensor], k: int, health: dict | None = None, faults: tuple = (),
          duration_s: float = 50.0) -> Case:
    fs, n = RATES[k % len(RATES)]
    return Case(sid, sensors, fs=fs, n=n, duration_s=duration_s, health=dict(health or {}), t0=T0,
                faults=[Fault(s, kind, ONSET) for s, kind in faults], seed=100 + k, seq0=7 ** 20 + 31 * k)


SINGLE = {  # screen id -> (layout, faulty sensor, fault)
    "dead-const": (FOUR, "FE-left", "dead_const"), "dead-const6": (SIX, "s_3", "dead_const"),
    "dead-zero4": (FOUR, "DE-right", "dead_zero"), "flip-x": (FIVE, "R1", "flip:x"),
    "flip-y": (FOUR, "FE-right", "flip:y"), "flip-y8": (EIGHT, "ch05", "flip:y"),
    "swap-xy": (FOUR, "DE-left", "swap:xy"), "swap-xy6": (SIX, "s_6", "swap:xy"),
    "removed": (EIGHT, "ch02", "removed"), "drift": (FOUR, "DE-right", "drift:0.3"),
    "gain-5": (EIGHT, "ch01", "gain:0.95"),
    "clip": (FOUR, "DE-left", "clip:25"),  # a sensor of too small a range: ±2.5 g, against 3 g peaks on Y
    "renamed": (FOUR, "FE-right", "renamed"),  # FE-right's channel renamed FE-right-new: FE-right sends no data
    "ac-dead": (FOUR, "FE-left", "dead_zero"), "ac-flip-x": (SIX, "s_2", "flip:x"),
    "ac-swap-xy": (EIGHT, "ch03", "swap:xy"),
    "swap-xy-wander": (FOUR, "DE-left", "swap:xy"),
    "plate-flip-y": (FOUR, "FE-right", "flip:y"), "plate-gain-5": (EIGHT, "ch01", "gain:0.95"),
    "plate-swap-xy6": (SIX, "s_6", "swap:xy"), "plate-drift": (FIVE, "L2", "drift:0.3"),
}
AC_COUPLED = {"ac-dead", "ac-flip-x", "ac-swap-xy"}  # no gravity, no offsets in the readings
PLATE = 2.0  # m/s² RMS per axis of each sensor's own side-plate modes (8× the speed and up), "plate-" cases
KNOCKS = {  # screen id -> (layout, sensor, a knock of this peak (m/s²) every so often (s)): a sensor that is fine
    "knock50": (FOUR, "FE-left", "knock:50:5"), "knock100": (SIX, "s_2", "knock:100:7"),
    "knock30-3s": (EIGHT, "ch04", "knock:30:3"),
}
WANDERING = {"swap-xy-wander"}  # running 1 % below the design speed, swinging by ±0.5 % over 30 s
TOO_FEW = {  # screen id -> (layout, the two sensors that die)
    "line3": (FIVE, ("R1", "R2")), "left2": (FOUR, ("FE-left", "DE-right")),
}


def _cases() -> list[Case]:
    cases = [_case("healthy4", FOUR, 0), _case("healthy8", EIGHT, 3), _case("b4", FOUR, 1, B65),
             _case("b6", SIX, 2, B65), _case("b8", EIGHT, 3, B65)]
    for k, (sid, (layout, name, kind)) in enumerate(SINGLE.items()):
        for case in (_case(f"h-{sid}", layout, k, None, ((name, kind),)),
                     _case(f"b-{sid}", layout, k + 1, B65, ((name, kind),))):
            case.dc = sid not in AC_COUPLED
            case.wander, case.speed = (0.005, 0.99) if sid in WANDERING else (0.0, 1.0)
            cases.append(case)
    for case in cases:
        case.local = PLATE if case.screen_id[2:].startswith("plate-") else 0.0
    for k, (sid, (layout, name, kind)) in enumerate(KNOCKS.items()):
        cases += [_case(f"h-{sid}", layout, k, None, ((name, kind),)), _case(f"b-{sid}", layout, k + 1, B65, ((name, kind),))]
    cases.append(_case("plate-healthy", SIX, 2))
    cases[-1].local = 2 * PLATE
    for k, (sid, (layout, names)) in enumerate(TOO_FEW.items()):
        faults = ((names[0], "removed" if k else "dead_const"), (names[1], "dead_zero"))
        cases.append(_case(f"h-{sid}", layout, k, None, faults))
        cases.append(_case(f"b-{sid}", layout, k + 1, B65, faults))
    cases.append(_case("b5-drift", FIVE, 0, B65, (("L2", "drift:0.3"),), duration_s=70.0))
    return cases


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    path = write_mcap(tmp_path_factory.mktemp("field") / "field.mcap", _cases())
    return replay([path])


def _alerts(result, sid: str, kind: str) -> list:
    return [a for a in result.alerts if a.screen_id == sid and a.kind == kind and a.active]


def _hops(result, sid: str, after: float = 0.0) -> list:
    return [f for f in result.features if f.screen_id == sid and f.time > T0 + after]


def _summary(result, sid: str) -> dict:
    return next(s for s in result.summaries() if s["screen_id"] == sid)


@pytest.mark.parametrize("sid", ["healthy4", "healthy8"])
def test_a_healthy_screen_raises_nothing_and_ends_healthy(field, sid):
    assert [a.kind for a in field.alerts if a.screen_id == sid] == []
    assert _summary(field, sid)["state"] == "healthy"


@pytest.mark.parametrize("sid", ["b4", "b6", "b8"])
def test_b_at_65_percent_is_found_at_b(field, sid):
    s = _summary(field, sid)
    assert (s["state"], s["location"]) == ("faulty", "B")
    assert s["health"] == pytest.approx(0.65, abs=0.02)
    assert {a.location for a in _alerts(field, sid, "spring_fault")} == {"B"}


@pytest.mark.parametrize("sid", list(SINGLE))
@pytest.mark.parametrize("screen", ["h", "b"])
def test_a_faulty_sensor_is_named_within_30_s_and_no_other(field, sid, screen):
    _, name, _ = SINGLE[sid]
    named = _alerts(field, f"{screen}-{sid}", "sensor_fault")
    assert {a.location for a in named} == {name}
    assert 0 <= min(a.time for a in named) - (T0 + ONSET) <= 30.0


@pytest.mark.parametrize("sid", list(SINGLE))
def test_a_faulty_sensor_raises_no_spring_fault_on_a_healthy_screen(field, sid):
    assert _alerts(field, f"h-{sid}", "spring_fault") == []
    assert _summary(field, f"h-{sid}")["state"] == "healthy"


@pytest.mark.parametrize("sid", list(SINGLE))
def test_a_faulty_sensor_leaves_b_found_at_b(field, sid):
    s = _summary(field, f"b-{sid}")
    assert (s["state"], s["location"]) == ("faulty", "B")
    assert s["health"] == pytest.approx(0.65, abs=0.02)


@pytest.mark.parametrize("sid", list(SINGLE))
def test_a_b_screen_is_never_judged_healthy_while_one_sensor_goes_wrong(field, sid):
    hops = _hops(field, f"b-{sid}")
    assert hops and all(str(f.state) != "healthy" for f in hops)


@pytest.mark.parametrize("sid", list(SINGLE))
def test_the_b_alarm_stays_raised_while_one_sensor_goes_wrong(field, sid):
    assert [a.location for a in field.alerts if a.screen_id == f"b-{sid}" and a.kind == "spring_fault"] == ["B"]


def test_a_b_screen_is_never_judged_healthy_while_a_gain_drifts_on_five_sensors(field):
    hops = _hops(field, "b5-drift")
    assert hops and all(str(f.state) != "healthy" for f in hops)


@pytest.mark.parametrize("sid", list(TOO_FEW))
@pytest.mark.parametrize("screen", ["h", "b"])
def test_too_few_good_sensors_name_both_and_go_unknown_never_a_spring_fault(field, sid, screen):
    _, names = TOO_FEW[sid]
    named = _alerts(field, f"{screen}-{sid}", "sensor_fault")
    assert {a.location for a in named} == set(names)
    assert max(min(a.time for a in named if a.location == n) for n in names) - (T0 + ONSET) <= 30.0
    late = _hops(field, f"{screen}-{sid}", ONSET + 5.0)
    assert late and all(str(f.state) == "unknown" and "six motions" in f.reason for f in late)
    assert [a for a in _alerts(field, f"{screen}-{sid}", "spring_fault") if a.time > T0 + ONSET] == []


def test_b_at_65_percent_losing_two_of_four_sensors_is_never_called_healthy(field):
    assert all(str(f.state) != "healthy" for f in _hops(field, "b-left2"))
    assert _summary(field, "b-left2")["state"] != "healthy"


def test_a_position_that_changes_is_refused_and_counted(tmp_path):
    def moved():
        for k, b in enumerate(accel_blocks(_case("moved", FOUR, 0, duration_s=30.0))):
            if k >= 200:
                next(s for s in b["sensors"] if s["name"] == "FE-left")["position"] = [2.4, 0.1, 0.25]
            yield b

    result = replay([write_blocks(tmp_path / "moved.mcap", "moved", moved())])
    assert sum(result.pipeline.rejected.values()) == 100


def _status(session: zenoh.Session, sid: str) -> dict:
    return next(json.loads(r.ok.payload.to_bytes()) for r in session.get(f"screens/{sid}/status") if r.ok)


def test_live_a_miswired_sensor_is_named_and_hostile_blocks_refused_over_real_zenoh(tmp_path):
    start = float(int(time.time()))
    case = Case("live-swap", FOUR, fs=1000.0, n=100, duration_s=25.0, t0=start, seq0=99,
                faults=[Fault("DE-left", "swap:xy", 10.0)])
    with daemon(tmp_path / "rec") as (port, proc, _):
        with client(port) as s:
            alerts = Collector(s)
            pub = s.declare_publisher("screens/live-swap/accel", encoding=zenoh.Encoding.APPLICATION_JSON,
                                      congestion_control=zenoh.CongestionControl.BLOCK)  # DROP loses blocks: a busy daemon
            # a new publisher learns of the daemon's subscriber a moment late: a put before that is lost
            assert wait_until(lambda: bool(getattr(pub.matching_status, "matching", pub.matching_status)), 10.0)
            for k, block in enumerate(accel_blocks(case)):
                wait_until(lambda: time.time() >= start + (k + 1) * case.n / case.fs, 5.0)
                pub.put(json.dumps(block))
                if k == 50:
                    hostile = hostile_blocks(block)
                    for payload, _ in hostile.values():
                        pub.put(payload)
            assert alerts.wait(lambda c: any(a["kind"] == "sensor_fault" for a in c.alerts), 15.0)
            assert wait_until(lambda: _status(s, "live-swap")["blocks"] == 250, 15.0)  # all taken off the queue
            status = _status(s, "live-swap")
        assert proc.poll() is None
    named = [a for a in alerts.alerts if a["kind"] == "sensor_fault" and a["active"]]
    assert {a["location"] for a in named} == {"DE-left"}
    assert min(a["time"] for a in named) - (start + 10.0) <= 30.0
    assert [a for a in alerts.alerts if a["kind"] == "spring_fault"] == []
    expected: dict[str, int] = {}
    for _, reason in hostile.values():
        expected[reason] = expected.get(reason, 0) + 1
    assert status["rejected"] == expected
    recorded = replay(sorted((tmp_path / "rec").glob("*.mcap")))
    assert {a.location for a in recorded.alerts if a.kind == "sensor_fault" and a.active} == {"DE-left"}


@pytest.mark.parametrize("sid", list(KNOCKS))
@pytest.mark.parametrize("screen", ["h", "b"])
def test_a_knocked_sensor_is_kept_and_every_hop_after_the_knocks_is_diagnosed(field, sid, screen):
    """A rock striking near a sensor now and then (a knock of up to 10 g, 2 ms, every 3-7 s) is no sensor fault:
    before, the first knocks left the sensor out for good, and each block a knock spoilt, held in doubt, restarted
    the window, so that the screen went unknown for as long as the knocks came."""
    got = f"{screen}-{sid}"
    assert _alerts(field, got, "sensor_fault") == []
    hops = _hops(field, got, ONSET)
    assert len(hops) >= (50.0 - ONSET) / MonitorConfig().pipeline.hop_s - 1  # every hop after the onset, but the last
    assert all(str(f.state) == ("healthy" if screen == "h" else "faulty") for f in hops)
    if screen == "b":
        assert [a.location for a in field.alerts if a.screen_id == got and a.kind == "spring_fault"] == ["B"]


def test_side_plate_modes_leave_a_healthy_screen_healthy(field):
    """Each sensor's own side-plate vibration (4 m/s² RMS per axis, above 8× the speed) is not rigid motion,
    and no sensor's fault: the sensor check judges the band in which the box is rigid. The noise measure takes
    it for white noise, so the fit's health σ (7.5 %) could not show a loss of 20 %: unknown, never faulty."""
    assert [a.kind for a in field.alerts if a.screen_id == "plate-healthy"] == []
    hops = _hops(field, "plate-healthy", after=20.0)
    assert hops and all(f.state == "healthy" or "too noisy to rule out a fault" in f.reason for f in hops)
