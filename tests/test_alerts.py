"""The alert state machine: no chatter, levels, hysteresis, clears."""

import numpy as np

from monitor.diagnosis.alerts import AlertSettings, SpringFaultTracker


def feed(tracker, times, states, locations, healths):
    out = []
    for t, s, loc, h in zip(times, states, locations, healths):
        out += tracker.update(float(t), s, loc, h)
    return out


def test_noise_around_a_threshold_does_not_chatter():
    rng = np.random.default_rng(0)
    t = np.arange(0, 2000, 2.0)
    health = 0.9 + rng.normal(0, 0.01, t.size)  # straddles the warning threshold
    tr = SpringFaultTracker("s", AlertSettings())
    out = feed(tr, t, ["faulty"] * t.size, ["B"] * t.size, health)
    assert tr.raised <= 1 and len(out) <= 2


def test_levels_escalate_and_lower_with_hysteresis():
    s = AlertSettings(on_delay_s=4, clear_delay_s=6, hysteresis=0.03)
    tr = SpringFaultTracker("s", s)
    t = np.arange(0, 200, 2.0)
    h = np.concatenate([np.full(20, 0.85), np.full(20, 0.6), np.full(20, 0.15), np.full(20, 0.72), np.full(20, 1.0)])
    states = ["faulty"] * 80 + ["healthy"] * 20
    out = feed(tr, t, states, ["C"] * 100, h)
    assert [(a.level, a.active) for a in out] == [("warning", True), ("alarm", True), ("critical", True),
                                                 ("alarm", True), ("alarm", False)]
    assert "replace" in out[2].message
    # 0.72 is above alarm (0.70) but within its hysteresis: stays alarm, never drops to warning
    assert out[3].time >= 60 * 2 + 6 and tr.raised == 1


def test_unknown_windows_neither_raise_nor_clear():
    tr = SpringFaultTracker("s", AlertSettings(on_delay_s=4, clear_delay_s=4))
    out = feed(tr, range(0, 20, 2), ["faulty"] * 10, ["A"] * 10, [0.5] * 10)
    assert len(out) == 1
    out = feed(tr, range(20, 60, 2), ["unknown"] * 20, [None] * 20, [None] * 20)
    assert out == [] and tr.level == "alarm"


def test_location_change_is_confirmed_before_it_is_sent():
    tr = SpringFaultTracker("s", AlertSettings(on_delay_s=4))
    feed(tr, range(0, 10, 2), ["faulty"] * 5, ["A"] * 5, [0.5] * 5)
    out = feed(tr, range(10, 14, 2), ["faulty"] * 2, ["D"] * 2, [0.5] * 2)
    assert out == []  # a single window's other answer is not enough
    out = feed(tr, range(14, 30, 2), ["faulty"] * 8, ["D"] * 8, [0.5] * 8)
    assert [a.location for a in out] == ["D"] and tr.raised == 1


def test_hops_judged_healthy_for_want_of_evidence_hold_the_alert_while_the_group_s_fit_is_within_hysteresis():
    """A fault near the warning level under heavy noise: hops alternate faulty at 0.89 and healthy (the fault not
    told from the noise) whose fit still gives the group 0.91-0.92. That held the alert no longer than the clear
    delay and it chattered; it holds now, and clears once the group's fitted health is back (springs replaced)."""
    s = AlertSettings(on_delay_s=4, clear_delay_s=10, hysteresis=0.03)
    tr = SpringFaultTracker("s", s)
    out = []
    for k, t in enumerate(np.arange(0, 600, 2.0)):
        faulty = k % 12 < 4
        out += tr.update(float(t), "faulty" if faulty else "healthy", "C" if faulty else None,
                         0.89 if faulty else 1.0, None if faulty else 0.915)
    assert [(a.level, a.active) for a in out] == [("warning", True)]
    out = [a for t in np.arange(600, 640, 2.0) for a in tr.update(float(t), "healthy", None, 1.0, 0.99)]
    assert [(a.active, a.time) for a in out] == [(False, 610.0)]
    plain = SpringFaultTracker("s", s)  # without the fit's health (not known): cleared as before
    got = [a for k, t in enumerate(np.arange(0, 600, 2.0))
           for a in plain.update(float(t), "faulty" if k % 12 < 4 else "healthy", "C", 0.89, None)]
    assert plain.raised > 1 and any(not a.active for a in got)


def test_an_alarm_lowered_by_the_group_s_fitted_health_says_that_health_not_the_hop_s():
    s = AlertSettings(on_delay_s=4, clear_delay_s=10, hysteresis=0.03)
    tr = SpringFaultTracker("s", s)
    out = [a for t in range(0, 10, 2) for a in tr.update(float(t), "faulty", "B", 0.6)]
    assert [a.level for a in out] == [s.level_for(0.6)] and s.level_for(0.6) != "warning"
    out = [a for t in range(10, 40, 2) for a in tr.update(float(t), "healthy", None, 1.0, fitted=0.8)]
    (low,) = out
    assert low.active and low.level == "warning" and low.health == 0.8 and "health 80%" in low.message, low
