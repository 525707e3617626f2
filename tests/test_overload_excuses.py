"""The excuses for gaps the monitor made itself (blocks dropped on a full queue, or shed): they reach the
block they belong to, bounded without losing the ones that matter, never for a silence that is the
sensor's, and never make the monitor's own id a shed screen."""

from __future__ import annotations

import time

from monitor.io.codec import encode
from monitor.live.ingest import ingest
from monitor.live.overload import Overload
from monitor.live.shedding import ShedSettings, rank
from monitor.pipeline.core import Pipeline
from monitor.records import Alert

from .test_shedding import _blocks


def test_a_churn_of_ids_never_seen_again_does_not_use_up_the_excuses():
    """Shed blocks of 10,000 ids that never come back, and excuses never claimed (a block the worker took
    before its excuse was written, or left at stop): a real screen's loss afterwards is still excused."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=5.0)
    ov.shedder.keep = 0.01
    churn = [f"screens/churn{i}/centroid" for i in range(10_000)]
    assert sum(not ov.admits(k) for k in churn) > 9000
    ov.shedder.keep = 1.0
    for k in churn:  # each gets an excuse no batch ever asks for
        ov.queued(k, time.monotonic())
    for i in range(10_000):
        ov.lost(f"screens/gone{i}/centroid")
        ov.queued(f"screens/gone{i}/centroid", time.monotonic())
    k = "screens/s1/centroid"
    ov.lost(k)
    ov.queued(k, t := time.monotonic())
    assert ov.excused([(k, b"", t - 0.1, "json"), (k, b"", t, "json")]) == {1}


def test_a_block_that_comes_long_after_its_keys_last_loss_is_not_excused():
    """The queue lost a block, then nothing came on that key for longer than stale_after_s: that silence is
    the sensor's, so the block after it is no excused gap (while the daemon is backlogged, the sequencer's
    judgement by the blocks' times is the only sensor_stale there is)."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=0.3)
    k = "screens/s1/centroid"
    ov.lost(k)
    soon = time.monotonic()
    ov.queued(k, soon)
    ov.lost(k)
    time.sleep(0.4)
    late = time.monotonic()
    ov.queued(k, late)
    assert ov.excused([(k, b"", soon, "json"), (k, b"", late, "json")]) == {0}


def test_an_excused_gap_of_a_screen_new_in_the_batch_is_excused_as_one_block_at_a_time():
    """The daemon's ingest of a backlog: a screen's first blocks, then blocks the queue lost (6 s), then the
    excused one, all in one batch: no sensor_stale, as when each payload is ingested on its own."""
    blocks = _blocks(8.0)
    kept = blocks[:5] + blocks[65:70]
    payloads = [(f"screens/{b.screen_id}/centroid", encode(b, "json"), "json") for b in kept]

    def kinds(gots):
        return [a.kind for g in gots for a in g.outputs if isinstance(a, Alert)]

    one = Pipeline()
    alone = kinds([g for i, p in enumerate(payloads) for g in ingest(one, "screens", [p], 5.0, {0} if i == 5 else ())])
    batched = kinds(ingest(Pipeline(), "screens", payloads, 5.0, {5}))
    assert "sensor_stale" not in alone
    assert batched == alone


def test_blocks_on_the_monitor_s_own_id_are_never_a_shed_screen():
    """A sensor publishing on <prefix>/_monitor/centroid while the daemon sheds (its rank is under 0.2):
    _monitor is never listed as a shed screen nor raises not_monitored (its blocks are refused as ever)."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=5.0)
    ov.shedder.keep = 0.01
    assert rank("_monitor") >= 0.01
    ov.admits("screens/_monitor/centroid")
    alerts = ov.tick(time.monotonic(), 0.0, 0, [], {})
    assert "_monitor" not in ov.arrived
    assert not [a for a in alerts if a.kind == "not_monitored"], alerts


def test_the_excuses_of_blocks_the_full_queue_refused_never_push_out_those_of_queued_blocks():
    """A queue full for a while: every block of a busy key is told queued, then refused; the excuse of a
    block of another key that did get in, still waiting in the queue, is there when the worker asks."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=5.0)
    waiting = "screens/s1/centroid"
    ov.lost(waiting)
    ov.queued(waiting, t := time.monotonic())
    busy = "screens/s2/centroid"
    ov.lost(busy)
    for _ in range(20_000):
        ov.queued(busy, arrival := time.monotonic())
        ov.lost(busy, arrival)  # queue.Full
    assert ov.excused([(waiting, b"", t, "json")]) == {0}


def test_a_cut_sheds_the_queued_blocks_of_the_screens_it_turns_away_and_their_gap_is_excused():
    """Blocks queued before a cut: those of the screens it sheds are not analysed (their backlog would be
    worked off first and look like an overload that lasts), they count as shed, and the first block the
    screen gets queued once it is taken back is excused."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=5.0)
    low, high = sorted(["a", "b", "c", "d", "e"], key=rank)[0], sorted(["a", "b", "c", "d", "e"], key=rank)[-1]
    items = []
    for i in range(4):
        for sid in (low, high):
            k = f"screens/{sid}/centroid"
            assert ov.admits(k)
            ov.queued(k, t := time.monotonic() + i * 1e-3)
            items.append((k, b"", t, "json"))
    assert ov.still_kept(items) is items  # nothing shed: the batch as it is
    ov.shedder.keep = (rank(low) + rank(high)) / 2  # the cut
    assert [k for k, *_ in ov.still_kept(items)] == [f"screens/{low}/centroid"] * 4
    assert ov.blocks_shed == 4 and ov.is_shed(high) and high in ov.arrived
    ov.shedder.keep = 1.0  # taken back
    k = f"screens/{high}/centroid"
    assert ov.admits(k)
    ov.queued(k, t := time.monotonic())
    assert ov.excused([(k, b"", t, "json")]) == {0}


def test_a_screen_taken_back_while_its_blocks_are_still_queued_gets_its_gap_excused():
    """A cut sheds the first batch of a screen's queued blocks; the screen is taken back before the worker
    takes the rest (queued before the cut, so no excuse was written for them): the first of those is the
    first after the loss and is excused; one that came a whole stale_after_s after the shed ones is not."""
    ov = Overload(ShedSettings(), evict_after_s=600.0, stale_after_s=5.0)
    sid, k = "x1", "screens/x1/centroid"
    t = time.monotonic()
    items = [(k, b"", t + i * 1e-3, "json") for i in range(4)] + [(k, b"", t + 6.0, "json")]
    for it in items:
        assert ov.admits(k)
        ov.queued(k, it[2])
    ov.shedder.keep = rank(sid) / 2  # the cut
    assert ov.still_kept(items[:2]) == [] and ov.blocks_shed == 2
    ov.shedder.keep = 1.0  # taken back before the worker takes the rest
    assert ov.still_kept(items[2:4]) == items[2:4]
    assert ov.excused(items[2:4]) == {0} and ov.excused(items[2:4]) == set()  # once
    ov.shedder.keep = rank(sid) / 2
    ov.still_kept(items[:2])
    ov.shedder.keep = 1.0
    assert ov.excused(items[4:]) == set()  # 6 s after the shed ones: the sensor's own silence
