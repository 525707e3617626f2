"""Batched analysis (many blocks of a screen per call) against one block at a time: replay of every
shipped recording and of a troubled one (gaps, a silence, repeats, out-of-order blocks, a sensor clock
reset, a rate change, refused payloads, an accelerometer screen), the same features, alerts,
refusals and summaries; and the demodulator's segments for any split of the samples."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from monitor.dsp.demod import Demodulator
from monitor.io.codec import encode, leaf_of
from monitor.io.contract import key
from monitor.io.recorder import Recorder
from monitor.io.replay import ReplayResult, replay
from monitor.physics.accelerometers import default_layout
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate, simulate_fleet
from monitor.errors import InvalidBlock
from monitor.pipeline.batching import BATCH_BLOCKS
from monitor.pipeline.core import Pipeline
from monitor.records import Block

RECORDINGS = sorted((Path(__file__).parent.parent / "recordings").glob("*.mcap"))
T0 = 1765000000.0
MODEL = ScreenModel()


def same(a, b, where="") -> None:
    """Equal, numbers within 1e-9 relative or 1e-12 absolute (recursively)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and not isinstance(a, bool):
        assert isinstance(b, float) and (a == b or abs(a - b) <= max(1e-12, 1e-9 * abs(a))), (where, a, b)
    else:
        assert a == b, (where, a, b)


def replayed(paths: list[Path], batch: int) -> tuple[ReplayResult, dict[str, list]]:
    """The replay, and what on_block and on_outputs heard, per screen in order."""
    heard: dict[str, list] = {}

    def on_outputs(outs):
        for o in outs:
            heard.setdefault(o.screen_id, []).append(o.to_dict())

    result = replay(paths, on_block=lambda topic, b, _: heard.setdefault(b.screen_id, []).append((topic, b.seq)),
                    on_outputs=on_outputs, batch=batch)
    return result, heard


def assert_same(paths: list[Path], batch: int = BATCH_BLOCKS) -> ReplayResult:
    one, heard1 = replayed(paths, 1)
    many, heard2 = replayed(paths, batch)
    assert one.features and len(one.features) == len(many.features)
    same([f.to_dict() for f in one.features], [f.to_dict() for f in many.features], "features")
    key_of = [(a.screen_id, a.kind, a.level, a.time, a.location, a.active) for a in one.alerts]
    assert key_of == [(a.screen_id, a.kind, a.level, a.time, a.location, a.active) for a in many.alerts]
    same([a.to_dict() for a in one.alerts], [a.to_dict() for a in many.alerts], "alerts")
    assert one.pipeline.rejected == many.pipeline.rejected
    assert [f.blocks for f in one.files] == [f.blocks for f in many.files]
    same(one.summaries(), many.summaries(), "summaries")
    for sid in one.screen_ids:
        a, b = one.snapshot(sid), many.snapshot(sid)
        assert (a.blocks, a.samples, a.gaps, a.rejected, a.stale, a.alerts_raised) == \
               (b.blocks, b.samples, b.gaps, b.rejected, b.stale, b.alerts_raised)
        same(a.t_last, b.t_last, "t_last")
    same(heard1, heard2, "hooks")  # each screen's blocks and outputs, each block's outputs right after it
    return many


@pytest.mark.parametrize("path", RECORDINGS, ids=[p.stem for p in RECORDINGS])
def test_every_shipped_recording_is_the_same_batched(path):
    assert_same([path])


def troubled_blocks() -> list[tuple[str, Block | bytes]]:
    """(topic, block or raw payload) of three screens, with everything a sensor and a network do."""
    a, b = (list(simulate(MODEL, sc)) for sc in (
        Scenario(screen_id="a", duration_s=40, fault_group="B", fault_health=0.6, onset_s=10, seed=3),
        Scenario(screen_id="b", duration_s=20, seed=4)))
    b += list(simulate(MODEL, Scenario(screen_id="b", duration_s=20, fs=500.0, block=50, t0=T0 + 20, seed=5)))
    for k, blk in enumerate(b[200:]):  # the 500 Hz part goes on numbering
        blk.seq = 200 + k
    a = a[:40] + a[41:60] + [a[40], a[59]] + a[60:100] + a[105:150] + a[220:330] + a[200:225] + a[331:]
    c = list(simulate(MODEL, Scenario(screen_id="c", duration_s=20, seed=6, accel=default_layout())))
    merged = [(key("screens", blk.screen_id, leaf_of(blk)), blk) for blk in interleaved(a, b, c)]
    merged.insert(300, ("screens/a/centroid", b"{not json"))
    merged.insert(500, ("screens/a/centroid", b[30]))  # b's block on a's key
    merged.insert(700, ("screens/b/accel", replace(c[5], screen_id="b")))  # accelerometers on a centroid screen
    merged.insert(900, ("screens/c/centroid", replace(b[90], screen_id="c")))  # and the other way round
    return merged


def interleaved(*screens: list[Block]) -> list[Block]:
    """The screens' blocks interleaved by position (each screen's own order kept, even when out of time)."""
    out: list[Block] = []
    for i in range(max(map(len, screens))):
        out += [s[i] for s in screens if i < len(s)]
    return out


def write_troubled(path: Path) -> Path:
    """:func:`troubled_blocks` recorded at ``path``."""
    with Recorder(path) as rec:
        for topic, item in troubled_blocks():
            if isinstance(item, bytes):
                rec.write(topic, T0, item)
            else:
                rec.write(topic, item.t0, encode(item, "json"), item.seq)
    return path


def test_a_troubled_recording_is_the_same_batched(tmp_path):
    path = write_troubled(tmp_path / "troubled.mcap")
    for batch in (BATCH_BLOCKS, 7):
        many = assert_same([path], batch)
    rej = many.pipeline.rejected
    assert {"bad_json", "id_mismatch", "repeated_seq", "out_of_order", "mixed_input"} <= set(rej)
    assert rej["out_of_order"] >= 19  # the clock reset: 19 refused, then the timeline starts over
    assert many.snapshot("a").gaps >= 3 and many.snapshot("b").fs == 500.0
    assert any(a.kind == "sensor_stale" for a in many.alerts)
    assert {f.screen_id for f in many.features} == {"a", "b", "c"}
    assert any(f.time > T0 + 30 for f in many.features if f.screen_id == "b")  # features at 500 Hz too


def test_two_files_of_one_stream_are_the_same_batched(tmp_path):
    blocks = list(simulate_fleet(MODEL, [Scenario(screen_id="p", duration_s=30, seed=8),
                                         Scenario(screen_id="q", duration_s=30, seed=9, fault_group="C",
                                                  fault_health=0.5)]))
    paths = [tmp_path / "one.mcap", tmp_path / "two.mcap"]
    for path, part in zip(paths, (blocks[:333], blocks[333:])):
        with Recorder(path) as rec:
            for blk in part:
                rec.write(key("screens", blk.screen_id, "centroid"), blk.t0, encode(blk, "json"), blk.seq)
    many = assert_same(paths, 13)
    assert [f.blocks for f in many.files] == [333, len(blocks) - 333]


def test_the_demodulator_gives_the_same_segments_however_the_samples_are_split():
    rng = np.random.default_rng(1)
    t = np.arange(12000) / 1000.0
    y = np.sin(2 * np.pi * 16.4 * t) * rng.uniform(1e-3, 2e-3, (6, 1)) + 1e-5 * rng.standard_normal((6, 12000))
    cuts = np.unique(rng.integers(1, 12000, 150))
    one, many = Demodulator(16.167, 1000.0, 1.0, 0.1), Demodulator(16.167, 1000.0, 1.0, 0.1)
    a = [e for piece in np.split(y, cuts, axis=1) for e in one.update(piece)]
    b = [e for piece in np.split(y, cuts[::9], axis=1) for e in many.update(piece)]
    assert [e.k_end for e in a] == [e.k_end for e in b] and len(a) == (12000 - one.warmup_n) // one.seg_n
    for p, q in zip(a, b):
        assert (p.segment.t, p.segment.n) == (q.segment.t, q.segment.n)
        assert np.allclose(p.segment.phasor, q.segment.phasor, rtol=1e-9, atol=0)
        assert np.allclose(p.segment.noise2, q.segment.noise2, rtol=1e-9, atol=0)


def test_a_screen_s_blocks_in_one_call_give_the_same_outputs_as_one_by_one():
    blocks = list(simulate(MODEL, Scenario(duration_s=40, fault_group="A", fault_health=0.5, onset_s=5)))
    blocks = blocks[:50] + blocks[55:120] + [blocks[100]] + blocks[120:]  # a gap and a repeat
    one, many = Pipeline(), Pipeline()
    expected = []
    for blk in blocks:
        try:
            expected.append([o.to_dict() for o in one.update(blk)])
        except InvalidBlock as exc:
            expected.append(repr(exc))
    got = [repr(r) if isinstance(r, Exception) else [o.to_dict() for o in r] for r in many.update_many(blocks)]
    same(expected, got)
    assert sum(isinstance(r, str) for r in got) == 1 and sum(len(r) for r in got if isinstance(r, list)) > 10


def test_a_backlogged_daemon_analyses_in_batches_and_gives_the_one_at_a_time_results(tmp_path):
    """Live over real Zenoh: the worker held up while the troubled stream arrives, so it finds the
    stream queued and takes it in batches; its recording's features and alerts, its refusals and its
    screens' blocks are those of one block at a time (the input replayed with batch 1)."""
    import zenoh

    from monitor.io.reader import RecordingReader

    from .zenoh_helpers import live_monitor, wait_until

    items = troubled_blocks()
    one, _ = replayed([write_troubled(tmp_path / "troubled.mcap")], 1)
    with live_monitor(tmp_path / "rec") as (mon, s):
        with mon._lock:  # the worker stops at its first payload; the others queue up behind it
            for topic, item in items:
                payload = item if isinstance(item, bytes) else encode(item, "json")
                s.put(topic, payload, congestion_control=zenoh.CongestionControl.BLOCK)
            assert wait_until(lambda: mon._queue.unfinished_tasks == len(items), 30)
        assert mon.wait_idle(60)
        assert mon.counters.received == len(items) and mon.counters.dropped_queue_full == 0
        assert mon.counters.largest_batch > 100 and mon.counters.worker_errors == 0
        assert mon.pipeline.rejected == one.pipeline.rejected
        for sid in one.screen_ids:
            a, b = one.snapshot(sid), mon.pipeline.snapshot(sid)
            assert (a.blocks, a.gaps, a.rejected, a.alerts_raised) == (b.blocks, b.gaps, b.rejected, b.alerts_raised)
    recorded = [m for f in mon.recorder.files for m in RecordingReader(f)]
    live_features = [json.loads(m.data) for m in recorded if m.topic.endswith("/features")]
    live_alerts = [json.loads(m.data) for m in recorded if m.topic.endswith("/alerts")]
    by_screen = lambda ds: sorted(ds, key=lambda d: d["screen_id"])  # noqa: E731 (each screen's in order)
    same(by_screen([f.to_dict() for f in one.features]), by_screen(live_features), "features")
    same(by_screen([a.to_dict() for a in one.alerts]), by_screen(live_alerts), "alerts")
    assert len(live_features) > 10 and live_alerts


def test_the_daemon_s_ingest_of_a_backlog_counts_each_screen_s_refusals_as_one_payload_at_a_time():
    """A new screen's first blocks and its refused payloads (bad JSON, another screen's block, one too
    large) in one backlog: the screen's own refusal counts (its status reply) are those of one at a time."""
    from monitor.live.ingest import Oversized, ingest

    a = list(simulate(MODEL, Scenario(screen_id="a", duration_s=12, seed=1)))
    b = list(simulate(MODEL, Scenario(screen_id="b", duration_s=12, seed=2)))
    items = [(key("screens", blk.screen_id, "centroid"), encode(blk, "json"), "json") for blk in interleaved(a, b)]
    items[4:4] = [("screens/a/centroid", b"{not json", "json"), ("screens/b/centroid", encode(a[9], "json"), "json"),
                  ("screens/a/centroid", Oversized(1 << 30), "json"), ("screens/c/centroid", b"{", "json")]
    items += [("screens/c/centroid", encode(replace(a[0], screen_id="c"), "json"), "json")]
    one, many = Pipeline(), Pipeline()
    expected = [ingest(one, "screens", [item], 10 ** 10)[0] for item in items]
    got = ingest(many, "screens", items, 10 ** 10)
    outcome = lambda gs: [(g.screen_id, g.block and g.block.seq, [o.to_dict() for o in g.outputs]) for g in gs]  # noqa: E731
    assert outcome(expected) == outcome(got)
    assert one.rejected == many.rejected and sum(one.rejected.values()) == 4
    for sid in ("a", "b", "c"):
        assert one.snapshot(sid).rejected == many.snapshot(sid).rejected, sid
    assert one.snapshot("a").rejected == {"bad_json": 1, "too_large": 1}


@pytest.mark.parametrize("where", ["_signal", "hop_judged"])
def test_a_bug_in_one_screen_s_analysis_costs_the_daemon_only_that_screen_s_blocks_of_the_backlog(monkeypatch, where):
    """Fault injection (a stand-in for a bug): screen b's analysis raises in the middle of a backlog. The
    daemon's ingest counts b's blocks as ``internal_error``; every other screen's blocks are analysed and
    published exactly as one payload at a time, and no hop of theirs is left behind unjudged."""
    from monitor.live.ingest import ingest
    from monitor.pipeline.screen import ScreenPipeline

    real = getattr(ScreenPipeline, where)

    def buggy(self, *args):
        if self.screen_id == "b" and self.sequencer.blocks > 110:
            raise RuntimeError("injected")
        return real(self, *args)

    monkeypatch.setattr(ScreenPipeline, where, buggy)
    a, b, c = (list(simulate(MODEL, Scenario(screen_id=sid, duration_s=16, seed=k))) for k, sid in enumerate("abc"))
    items = [(key("screens", blk.screen_id, "centroid"), encode(blk, "json"), "json") for blk in interleaved(a, b, c)]
    ref, many = Pipeline(), Pipeline()
    alone = [ingest(ref, "screens", [item], 10 ** 10)[0] for item in items if "/b/" not in item[0]]  # no b at all
    got = [ingest(many, "screens", [item], 10 ** 10)[0] for item in items[:300]]  # 100 blocks each, one at a time
    got += ingest(many, "screens", items[300:], 10 ** 10)  # then the rest as a backlog
    outcome = lambda gs: [(g.block and g.block.seq, [o.to_dict() for o in g.outputs])  # noqa: E731
                          for g in gs if g.screen_id != "b"]
    assert outcome(got) == outcome(alone) and all(g.block is not None for g in got if g.screen_id != "b")
    assert sum(len(g.outputs) for g in got if g.screen_id == "a") >= 3 and ref.rejected == {}
    assert set(many.rejected) == {"internal_error"} and many.snapshot("a").rejected == {}
    assert many.snapshot("b").rejected["internal_error"] >= 1
    assert not any(many._screens[sid].pending for sid in "abc")
