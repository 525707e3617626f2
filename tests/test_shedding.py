"""Load shedding: under sustained overload the daemon keeps a subset of its screens whole, in turns (or a
stable subset), and says which screens it sheds; the blocks it loses itself are never a sensor's silence."""

from __future__ import annotations

import queue
import subprocess
import time
from dataclasses import replace

import pytest
import zenoh

from monitor.io.codec import encode
from monitor.pipeline.config import MonitorConfig
from monitor.live.shedding import Load, Shedder, ShedSettings, rank
from monitor.live.subset import key_screen
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate
from monitor.records import CentroidBlock

from .zenoh_helpers import (Collector, follow, hops_in, live_monitor, load_publisher, overloading_screens, quiesce,
                            recorded, wait_until)

# solo (run alone, after the others: README, Tests): the live load tests overload the daemon on purpose, and how
# many screens it keeps depends on the CPU it gets
pytestmark = pytest.mark.solo

# The live load tests' pace, and their load: as many screens (at least 60) as offer three times what the
# worker analyses, measured before each test (overloading_screens). A fixed load did not hold: 60 screens at 20x
# starved the kept ones on a day the machine ran at half speed (five kept), and at 10x it was not overloaded at
# all on a fast day (keep 1.0, nothing dropped).
LOAD_SPEED = 10.0
WINDOW_S, HOP_S = MonitorConfig().pipeline.window_s, MonitorConfig().pipeline.hop_s


def _run(shedder: Shedder, screens: int, per_screen: float, capacity: float, ticks: int,
         max_queue: float = 20000.0, gapped: float = 1.0) -> list[tuple[float, int]]:
    """A fluid model of the daemon: ``screens`` offering ``per_screen`` blocks/s each, a worker handling
    ``capacity`` blocks per busy second from a queue of ``max_queue`` (``gapped`` × that in a second after
    one that dropped blocks: screens with gaps have no windows to fit); per tick (keep, blocks dropped)."""
    ids = [f"s{i}" for i in range(screens)]
    queue, out, dropped = 0.0, [], 0.0
    for _ in range(ticks):
        rate = capacity * (gapped if dropped else 1.0)
        offered = sum(per_screen for sid in ids if shedder.keeps(sid))
        queue += offered
        dropped = max(0.0, queue - max_queue)
        queue -= dropped
        handled = min(queue, rate)
        queue -= handled
        shedder.update(Load(1.0, int(offered), int(handled), handled / rate, int(dropped), queue / rate))
        out.append((shedder.keep, int(dropped)))
    return out


def test_the_shedder_settles_on_what_the_worker_can_take_and_holds_it():
    """1,000 screens at 10 blocks/s into a worker of 4,000 blocks/s: the kept screens offer between 60 %
    and 100 % of that, nothing is dropped once settled, the kept subset never changes after, and all
    screens come back once the load is gone."""
    s = Shedder()
    got = _run(s, 1000, 10.0, 4000.0, 120)
    settled = got[40:]
    assert {keep for keep, _ in settled} == {settled[0][0]}, "the kept fraction moved after settling"
    assert all(dropped == 0 for _, dropped in settled)
    kept = sum(1 for i in range(1000) if s.keeps(f"s{i}"))
    assert 0.6 * 4000 <= kept * 10 <= 4000, kept
    assert got[0][0] == 1.0 and min(k for k, _ in got) >= s.settings.min_keep
    _run(s, 1000, 0.0, 4000.0, 21)  # at most two calm_s: the first may still see the load
    assert s.keep == 1.0


def test_one_cut_suffices_though_the_worker_seems_faster_while_it_drops():
    """While blocks are dropped every screen has gaps, so the worker seems 1.5x as fast as it is with whole
    screens: the cut aims low enough that the overload ends at once (no second overload, nothing dropped
    after), and the raise after the calm, measured on whole screens, lands between 60 % and 100 % of the
    real capacity and holds."""
    s = Shedder()
    got = _run(s, 1000, 10.0, 4000.0, 150, gapped=1.5)
    cut = next(i for i, (keep, _) in enumerate(got) if keep < 1.0)
    assert all(dropped == 0 for _, dropped in got[cut + 3:]), "overloaded again after the cut"
    settled = got[60:]
    assert {keep for keep, _ in settled} == {settled[0][0]}, "the kept fraction moved after settling"
    kept = sum(1 for i in range(1000) if s.keeps(f"s{i}"))
    assert 0.6 * 4000 <= kept * 10 <= 4000, kept
    assert len({keep for keep, _ in got}) <= 3  # every screen, the cut, the raise


def test_a_burst_the_worker_works_off_sheds_nothing():
    """A restart under a running fleet: 30 s of blocks at once, then the fleet's own rate, which the worker
    handles with room: the backlog shrinks every second, so no screen is shed."""
    s = Shedder()
    s.update(Load(1.0, 30000, 4000, 1.0, 0, 26000 / 4000))
    got = _run(s, 200, 10.0, 4000.0, 30, max_queue=1e9)
    assert s.keep == 1.0 and all(keep == 1.0 for keep, _ in got)



def test_a_cut_after_a_long_calm_is_sized_by_the_overload_not_by_the_calm_before():
    """An hour of a light load, then 3,000 blocks/s into a worker of 1,000: the first cut sheds what the
    overload needs at once (0.8 x 1,000 / 3,000), as it does for a daemon just started."""
    s, fresh = Shedder(), Shedder()
    for _ in range(3600):
        s.update(Load(1.0, 100, 100, 0.1, 0, 0.0))
    heavy = Load(1.0, 3000, 1000, 1.0, 2000, 6.0)
    for _ in range(s.settings.sustain):
        s.update(heavy)
        fresh.update(heavy)
    assert fresh.keep < 0.3
    assert s.keep == fresh.keep



def test_a_drop_now_and_then_under_a_steady_backlog_is_no_sustained_overload():
    """A worker that keeps up with a second of backlog (never under low_s, so never "calm"), and drops a
    few blocks once every 30 s (a burst from a reconnecting router): ten such drops over five minutes
    are not ten seconds of overload, and shed nothing."""
    s = Shedder()
    for t in range(600):
        s.update(Load(1.0, 1000, 1000, 0.9, 5 if t % 30 == 0 else 0, 1.0))
    assert s.keep == 1.0


def test_shed_screens_take_turns_of_turn_s_and_the_kept_share_holds_at_every_moment():
    """keep 0.3, turns of 60 s: over one round (200 s) each of 1,000 screens is kept for one stretch of
    60 s (give or take a tick) and shed the rest; at every tick 300 ± 50 are kept (the ranks are a hash); a fixed subset
    (turn_s 0) keeps the same screens at every tick."""
    ids = [f"s{i}" for i in range(1000)]
    for turn_s in (60.0, 0.0):
        s = Shedder(ShedSettings(turn_s=turn_s))
        s.keep = 0.3
        kept_at = []
        for _ in range(400):  # two rounds, one tick a second
            kept_at.append({sid for sid in ids if s.keeps(sid)})
            s.turn(1.0)
        assert all(250 < len(k) < 350 for k in kept_at), (min(map(len, kept_at)), max(map(len, kept_at)))
        if not turn_s:
            assert all(k == kept_at[0] for k in kept_at)
            continue
        for sid in ids:
            seen = "".join("k" if sid in k else "." for k in kept_at[100:300])  # one whole round
            stretches = [len(run) for run in seen.strip(".").split(".") if run] if seen[0] != "k" or seen[-1] != "k" \
                else [len(run) for run in (seen[seen.index("."):] + seen[:seen.index(".")]).split(".") if run]
            assert len(stretches) == 1 and 59 <= stretches[0] <= 61, (sid, stretches)


def test_in_turns_a_shed_screen_raises_not_monitored_once_and_it_clears_when_the_overload_ends():
    """An Overload whose screens take turns raises not_monitored for each screen once in the overload,
    however many turns it is shed for, and clears them all when every screen is analysed again."""
    from monitor.live.overload import Overload

    ov = Overload(ShedSettings(turn_s=5.0, calm_s=1e9), evict_after_s=600.0, stale_after_s=5.0)  # no raise
    ids = [f"s{i}" for i in range(50)]
    ov.shedder.keep = 0.4
    now, alerts = time.monotonic(), []
    for i in range(60):  # 60 s: 4.8 rounds of 12.5 s
        alerts += ov.tick(now + i, 0.0, 0, ids, {})
    assert ov.shedder.keep == 0.4
    raised = [a.screen_id for a in alerts if a.kind == "not_monitored" and a.active]
    assert sorted(raised) == sorted(set(raised)) and len(raised) == 50, len(raised)
    assert not [a for a in alerts if a.kind == "not_monitored" and not a.active]
    ov.shedder.keep = 1.0
    cleared = [a.screen_id for a in ov.tick(now + 61, 0.0, 0, ids, {}) if a.kind == "not_monitored" and not a.active]
    assert sorted(cleared) == sorted(ids)


def test_a_screen_with_an_active_spring_fault_is_never_shed():
    s = Shedder()
    s.keep = 0.05
    worst = max((f"s{i}" for i in range(100)), key=rank)
    assert not s.keeps(worst)
    s.protected.add(worst)
    assert s.keeps(worst)


def _blocks(seconds: float) -> list[CentroidBlock]:
    return [b for b in simulate(ScreenModel(), Scenario(duration_s=seconds, seed=3)) if isinstance(b, CentroidBlock)]


def test_blocks_the_daemon_drops_on_a_full_queue_are_a_gap_but_never_sensor_stale(tmp_path):
    """Over real Zenoh: the worker held up while 10 s of one screen's blocks arrive into a queue that takes
    a few, so the rest are dropped; the screen's analysis restarts at the gap, and no sensor_stale is
    raised, though the sequencer raises one for any gap of 5 s or more that the sensor makes."""
    blocks = _blocks(16.0)
    with live_monitor(tmp_path / "rec", max_queue_bytes=400_000) as (mon, s):
        c = Collector(s)
        arrived = lambda: mon.counters.received + mon.counters.dropped_queue_full + mon._queue.qsize()  # noqa: E731

        def put(b: CentroidBlock) -> None:
            s.put(f"screens/{b.screen_id}/centroid", encode(b, "json"), congestion_control=zenoh.CongestionControl.BLOCK)

        for i, b in enumerate(blocks[:20]):  # one at a time: all taken
            put(b)
            assert wait_until(lambda: arrived() > i and mon.wait_idle(1), 20)
        with mon._lock:  # the worker stops at its next payload; the queue fills behind it
            for b in blocks[20:120]:
                put(b)
            assert wait_until(lambda: mon._queue.unfinished_tasks + mon.counters.dropped_queue_full >= 100, 20)
        assert mon.wait_idle(30)
        for i, b in enumerate(blocks[120:], 120):  # one at a time again, after the backlog: all taken
            put(b)
            assert wait_until(lambda: arrived() > i and mon.wait_idle(1), 20)
        snap = mon.pipeline.snapshot(blocks[0].screen_id)
        assert mon.counters.dropped_queue_full >= 60 and snap.gaps >= 1
        time.sleep(0.5)
        assert not [a for a in c.alerts if a["kind"] == "sensor_stale"], c.alerts


def test_an_overloaded_daemon_sheds_a_stable_subset_says_so_and_keeps_the_rest_whole(tmp_path):
    """Over real Zenoh: screens at 10x real time, three times what the worker can analyse; a fixed
    subset (``--shed-turn-s 0``). The daemon sheds screens (their status says so, each raises not_monitored,
    the monitor raises overload), never those of --never-shed; in the run's last part every kept screen gets its
    features on every hop the blocks it got allow, nine in ten on every hop the blocks sent to it allow (its queue
    refusing none of theirs that cost a hop), the shed ones none; no sensor_stale while the blocks come; when the
    load ends every screen is taken back and the alerts clear."""
    seconds, speed = 300.0, LOAD_SPEED
    n = overloading_screens(tmp_path / "capacity", speed)
    settings = ShedSettings(sustain=2, calm_s=600.0, turn_s=0.0)  # no screen taken back while the load lasts
    never = {f"load0005{i}" for i in range(10)}
    with live_monitor(tmp_path / "rec", shed=settings, never_shed="load0005$*") as (mon, s):
        c = Collector(s)
        refused = refusals(mon)
        pub = load_publisher(mon.endpoint, n, seconds, speed)
        seen = next((st for st in reversed(follow(pub, mon.status)) if st), [])  # the last status replies
        assert pub.returncode == 0 and int(pub.stdout.read()) == n * seconds * 10
        assert quiesce(mon, c)
        shed = {st["screen_id"] for st in seen if st["shed"]}
        keep = seen[0]["monitor"]["shedding"]["keep"]
        assert shed and len(shed) < n and keep < 1.0
        by_rank = {f"load{i:05d}" for i in range(n) if rank(f"load{i:05d}") >= keep}
        assert len(never & by_rank) >= 3 and seen[0]["monitor"]["shedding"]["never_shed"] == "load0005$*"
        assert shed <= by_rank - never and by_rank - never - shed <= {"load00000"}  # the faulty one, if alerted
        raised = {a["screen_id"] for a in c.alerts if a["kind"] == "not_monitored" and a["active"]}
        assert shed <= raised
        assert any(a["screen_id"] == "_monitor" and a["kind"] == "overload" and a["active"] for a in c.alerts)
        times = [f["time"] for f in c.features]
        stale = [a for a in c.alerts if a["kind"] == "sensor_stale" and a["time"] < max(times)]
        assert not stale, stale[:3]  # only the silence after the run's end
        kept = {f"load{i:05d}" for i in range(n)} - raised
        last = {f["screen_id"]: f["time"] for f in c.features}
        assert all(last.get(sid, 0.0) < max(times) - 20.0 for sid in shed)  # they stopped when shed
        assert never <= kept and mon.counters.callback_errors == 0
        mon.overload.shedder.settings = replace(settings, calm_s=2.0)  # the load is gone: take them back soon
        assert wait_until(lambda: not mon.overload.alerted and mon.overload.shedder.keep == 1.0, 15)
        assert c.wait(lambda c: any(a["kind"] == "overload" and not a["active"] for a in c.alerts), 10)
        cleared = {a["screen_id"] for a in c.alerts if a["kind"] == "not_monitored" and not a["active"]}
        assert cleared == raised
    # The hops of the run's last part, from the recording (features too: Zenoh may drop a published one): every
    # one that the blocks each kept screen got allow; and every one that those and the blocks its queue refused
    # allow, for nine kept screens in ten (the others lose at most three windows to the queue). A CPU-starved
    # machine lost rows of blocks of every screen on the way, in Zenoh, though put with CongestionControl.BLOCK
    # (a CI run's kept screens all had 49 of 57 hops; README, Limits): those are no fault of the daemon's.
    got, had, features = recorded(tmp_path / "rec", kept, refused)
    stamps = [t for v in features.values() for t in v]
    late = min(stamps) + 0.6 * (max(stamps) - min(stamps))  # well after the cuts (in the first seconds)
    per = {sid: sum(t > late for t in features[sid]) for sid in kept}
    took = {sid: hops_in(got[sid], late, WINDOW_S, HOP_S) for sid in kept}
    offered = {sid: hops_in(had[sid], late, WINDOW_S, HOP_S) for sid in kept}
    figures = {sid: (per[sid], took[sid], offered[sid]) for sid in kept}  # (features, (allowed, runs) x2)
    assert all(per[sid] >= took[sid][0] - took[sid][1] for sid in kept), figures
    assert sum(per[sid] >= offered[sid][0] - offered[sid][1] for sid in kept) >= 0.9 * len(kept), figures
    assert all(per[sid] >= offered[sid][0] - 16 for sid in kept), figures
    due = int((max(stamps) - late) // HOP_S)
    assert all(took[sid][0] >= due // 2 for sid in kept), (due, figures)  # and most of their blocks came


def refusals(mon, screen: str = "") -> list[tuple[str, bytes, float, str]]:
    """The queued items (key, payload, arrival, encoding) that the in-process daemon ``mon``'s full queue refuses
    from now on (of ``screen`` only, if given: a run that never cuts refuses most blocks)."""
    out: list[tuple[str, bytes, float, str]] = []
    put = mon._queue.put_ranked

    def counted(item, rank_of):
        try:
            put(item, rank_of)
        except queue.Full:
            if not screen or key_screen(item[0]) == screen:
                out.append(item)
            raise

    mon._queue.put_ranked = counted
    return out



def test_in_turns_every_screen_is_analysed_and_the_faulty_one_found_though_it_ranks_to_be_shed(tmp_path):
    """Over real Zenoh: screens at 10x real time, three times what the worker can analyse, the shed
    screens taking turns of 4 s (40 s of sample time). Every screen gets features in a round after the cut,
    the shed set moves, the faulty screen (ranked among the first shed) is alerted at its group B in a turn and kept
    from then on; each not_monitored is raised once, and no sensor_stale while the blocks come."""
    seconds, speed = 900.0, LOAD_SPEED
    n = overloading_screens(tmp_path / "capacity", speed)
    assert rank("load00000") > 0.9
    # a turn of 40 s of sample time: a window (10 s) and hops to spare, should a block or two be dropped in it
    settings = ShedSettings(sustain=2, calm_s=600.0, turn_s=4.0)
    with live_monitor(tmp_path / "rec", shed=settings) as (mon, s):
        c = Collector(s)
        pub = load_publisher(mon.endpoint, n, seconds, speed)
        shed_sets = [frozenset(st["screen_id"] for st in sts if st["shed"]) for sts in follow(pub, mon.status)]
        assert pub.returncode == 0 and quiesce(mon, c)
        keep = mon.overload.shedder.keep
    assert keep < 0.5 and len({k for k in shed_sets if k}) > 3, [len(k) for k in shed_sets]
    assert any(a["kind"] == "overload" and a["active"] for a in c.alerts)
    times = [f["time"] for f in c.features]
    # every screen has had its turn once the phase has gone round, in turn_s / keep s of the wall clock
    # (Shedder.turn): speed times that of sample time. The slower the machine, the smaller keep and the longer a
    # round, so the part of the run looked at is 1.5 rounds long where the run allows (it was its last 60 %)
    span, round_s = max(times) - min(times), speed * settings.turn_s / keep
    late = min(times) + max(0.1 * span, min(0.4 * span, span - 1.5 * round_s))  # the cuts: in the first seconds
    assert max(times) - late > round_s, f"a round of the turns ({round_s:.0f} s at keep {keep:.3f}) outlasts the run"
    after = {f["screen_id"] for f in c.features if f["time"] > late}
    missing = sorted(set(f"load{i:05d}" for i in range(n)) - after)
    assert not missing, (f"keep {keep:.3f}, a round {round_s:.0f} s, from {late:.0f} s to {max(times):.0f} s", missing)
    faults = [a for a in c.alerts if a["kind"] == "spring_fault" and a["active"]]
    assert {(a["screen_id"], a["location"]) for a in faults} == {("load00000", "B")}
    raised = [a["screen_id"] for a in c.alerts if a["kind"] == "not_monitored" and a["active"]]
    assert raised and len(raised) == len(set(raised))
    assert not [a for a in c.alerts if a["kind"] == "sensor_stale" and a["time"] < max(times)]


def test_before_any_cut_a_full_queue_drops_the_blocks_of_the_screens_shed_first(tmp_path):
    """Over real Zenoh: screens at 10x real time, three times what the worker can analyse, and a controller
    that never cuts. The full queue drops blocks by the screens' shedding rank, so the lowest-ranked gets its
    features on every hop of the run's last part, the ten ranked lowest far more than the ten ranked highest,
    and those lose most of theirs (dropped alike, every screen lost some blocks in each window, so none got its
    features: 4 of 55 hops at 1,000 screens, README)."""
    seconds, speed = 300.0, LOAD_SPEED
    n = overloading_screens(tmp_path / "capacity", speed)
    ids = sorted((f"load{i:05d}" for i in range(n)), key=rank)
    with live_monitor(tmp_path / "rec", shed=ShedSettings(sustain=10**9)) as (mon, s):
        c = Collector(s)
        refused = refusals(mon, ids[0])
        pub = load_publisher(mon.endpoint, n, seconds, speed)
        follow(pub)
        assert pub.returncode == 0 and quiesce(mon, c)
        dropped, shed = mon.counters.dropped_queue_full, mon.overload.shedder.keep
    assert dropped > 0 and shed == 1.0 and not [a for a in c.alerts if a["kind"] == "not_monitored"]
    times = [f["time"] for f in c.features]
    late = min(times) + 0.6 * (max(times) - min(times))
    due = int((max(times) - late) // 2)
    per = {sid: sum(1 for f in c.features if f["screen_id"] == sid and f["time"] > late) for sid in ids}
    # how many screens the worker takes whole depends on the machine's speed (ten on an ordinary day, three on
    # one at half speed); whatever it is, they are the lowest-ranked: the first gets every hop that the blocks it
    # was sent allow, the queue refusing none (the recording: a starved machine lost rows of blocks in Zenoh, see
    # the stable-subset test), and the ten ranked lowest get far more than the ten ranked highest
    high = [sid for sid in ids[-10:] if sid != "load00000"]  # the faulty one: kept once its fault is raised
    _, had, features = recorded(tmp_path / "rec", {ids[0]}, refused)
    allowed, unbroken_runs = hops_in(had[ids[0]], late, WINDOW_S, HOP_S)
    first = sum(t > late for t in features[ids[0]])
    assert first >= allowed - unbroken_runs and allowed >= due // 2, (due, allowed, unbroken_runs, first,
                                                                       [per[i] for i in ids])
    assert sum(per[sid] for sid in ids[:10]) > 3 * sum(per[sid] for sid in high), (due, [per[i] for i in ids])
    assert all(per[sid] < due / 2 for sid in high), f"{due}: {[per[i] for i in ids]}"


def test_the_overload_alarm_clears_though_no_screen_was_shed():
    """A cut that sheds none of the known screens (all rank under the new keep) still raises overload on
    _monitor; when every screen is taken back, that alarm is cleared."""
    from monitor.live.overload import Overload

    ov = Overload(ShedSettings(sustain=1, calm_s=1.0), evict_after_s=600.0, stale_after_s=5.0)
    assert rank("a") < 0.5  # kept at any cut this test makes
    for _ in range(100):
        ov.admits("screens/a/centroid")
    ov.worked(100, 1.0, {"a": 10.0})  # 100 blocks/s offered, 100 handled per busy s, some dropped
    now = time.monotonic() + 1.0
    alerts = ov.tick(now, 6.0, 5, ["a"], {})
    assert 0.5 < ov.shedder.keep < 1.0 and not ov.alerted
    assert [(a.kind, a.active) for a in alerts] == [("overload", True)]
    for i in range(1, 6):  # calm, nothing offered: every screen again
        alerts += ov.tick(now + i, 0.0, 5, ["a"], {})
    assert ov.shedder.keep == 1.0
    assert [(a.kind, a.active) for a in alerts if a.screen_id == "_monitor"] == [("overload", True), ("overload", False)]



def test_a_screen_taken_back_while_its_blocks_come_raises_no_sensor_stale(tmp_path):
    """Over real Zenoh: the worker held up while a burst of one screen's blocks fills the queue, so the
    controller cuts and sheds the screen; its blocks keep coming at their own pace for longer than
    stale_after_s, and the controller takes it back (calm, nothing offered): no sensor_stale at all."""
    from monitor.diagnosis.alerts import AlertSettings
    from monitor.pipeline.config import MonitorConfig

    blocks = _blocks(14.0)
    sid = blocks[0].screen_id
    assert rank(sid) > 0.5
    cfg = MonitorConfig(alerts=AlertSettings(stale_after_s=2.0))
    settings = ShedSettings(sustain=1, calm_s=4.0, min_cut=0.5)  # one drop tick sheds it
    with live_monitor(tmp_path / "rec", config=cfg, shed=settings, max_queue_bytes=400_000) as (mon, s):
        c = Collector(s)

        def put(b):
            s.put(f"screens/{sid}/centroid", encode(b, "json"), congestion_control=zenoh.CongestionControl.BLOCK)

        for b in blocks[:10]:
            put(b)
        assert mon.wait_idle(30)
        with mon._lock:  # the worker stops at its next payload; the queue fills behind it
            for b in blocks[10:70]:
                put(b)
            assert wait_until(lambda: mon._queue.unfinished_tasks + mon.counters.dropped_queue_full >= 60, 20)
        for b in blocks[70:]:
            put(b)
            time.sleep(b.n / b.fs)
        assert mon.wait_idle(30)
        assert mon.counters.dropped_queue_full > 0 and mon.overload.blocks_shed >= 20
        assert mon.overload.shedder.keep == 1.0 and not mon.overload.is_shed(sid)
        assert c.wait(lambda c: any(a["kind"] == "not_monitored" and not a["active"] for a in c.alerts), 5)
        assert not [a for a in c.alerts if a["kind"] == "sensor_stale"], c.alerts


def test_monitor_run_takes_the_turns_length_and_0_for_a_fixed_subset():
    from monitor.apps.cli import build_parser
    from monitor.apps.run_workers import daemon_options

    turns = [daemon_options(build_parser().parse_args(["run", *argv])).shed.turn_s
             for argv in ([], ["--shed-turn-s", "0"], ["--shed-turn-s", "120"])]
    assert turns == [ShedSettings().turn_s, 0.0, 120.0] and turns[0] > 0
    assert daemon_options(build_parser().parse_args(["run", "--no-shed", "--shed-turn-s", "5"])).shed is None
