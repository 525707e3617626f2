"""Replay on every core: ``replay(jobs=N)`` and ``python -m replay --jobs N`` give what one process gives."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from monitor.io.codec import encode
from monitor.io.recorder import Recorder
from monitor.io.replay import ReplayResult, replay, replay_share
from monitor.io.replay_jobs import Share, plan

from .test_batching import RECORDINGS, T0, same, write_troubled


def assert_same_jobs(paths: list[Path], jobs: int) -> ReplayResult:
    one, many = replay(paths), replay(paths, jobs=jobs)
    assert one.features
    same([f.to_dict() for f in one.features], [f.to_dict() for f in many.features], "features")
    same([a.to_dict() for a in one.alerts], [a.to_dict() for a in many.alerts], "alerts")
    assert one.pipeline.rejected == many.pipeline.rejected and one.prefix == many.prefix
    assert [(f.blocks, f.complete, f.lost_bytes) for f in one.files] == \
           [(f.blocks, f.complete, f.lost_bytes) for f in many.files]
    assert one.screen_ids == many.screen_ids
    same(one.summaries(), many.summaries(), "summaries")
    for sid in one.screen_ids:
        a, b = one.snapshot(sid), many.snapshot(sid)
        assert (a.blocks, a.samples, a.gaps, a.rejected, a.alerts_raised) == \
               (b.blocks, b.samples, b.gaps, b.rejected, b.alerts_raised)
    return many


def test_two_screens_on_two_jobs_are_one_replay():
    two = next(p for p in RECORDINGS if p.stem == "two-screens")
    many = assert_same_jobs([two], 2)
    planned = plan([{sid: 1 for sid in many.screen_ids}], 2)
    shares = [replay_share([two], None, None, None, None, None, 50, Share(planned, k, 2))[0] for k in (0, 1)]
    assert [len(r.screen_ids) for r in shares] == [1, 1]  # each job replays a screen of its own, not both
    assert sorted(r.screen_ids[0] for r in shares) == many.screen_ids


def test_a_troubled_recording_and_a_file_cut_short_on_three_jobs(tmp_path):
    path = write_troubled(tmp_path / "troubled.mcap")
    many = assert_same_jobs([path], 3)
    assert {"bad_json", "id_mismatch", "out_of_order", "mixed_input"} <= set(many.pipeline.rejected)
    cut = tmp_path / "cut.mcap"  # no summary: the screens go by their hash
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    many = assert_same_jobs([cut, *RECORDINGS[:2]], 2)
    assert not many.files[0].complete


def test_the_plan_balances_blocks_and_the_command_takes_jobs(tmp_path):
    assert plan([{"a": 30, "b": 10, "c": 10, "d": 10}], 2) == {"a": 0, "b": 1, "c": 1, "d": 1}
    two = next(p for p in RECORDINGS if p.stem == "two-screens")
    copy = tmp_path / "two.mcap"
    shutil.copy(two, copy)
    runs = [subprocess.run([sys.executable, "-m", "replay", str(copy), "--json", "--quiet", "--jobs", jobs],
                           capture_output=True, text=True, timeout=120) for jobs in ("1", "2")]
    assert all(r.returncode == 0 for r in runs) and runs[0].stdout == runs[1].stdout and runs[0].stdout


@pytest.mark.parametrize("jobs", ["-1", "x"])
def test_bad_jobs_is_one_line(jobs):
    r = subprocess.run([sys.executable, "-m", "replay", str(RECORDINGS[0]), "--jobs", jobs],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--jobs" in r.stderr, r.stderr


def _damaged(tmp_path, chunk):
    """two-screens.mcap with 64 bytes flipped in the middle of its ``chunk``-th chunk (0-based), and what
    is read of it and of the whole: (file, its reader, its messages, the whole file's messages)."""
    from mcap.reader import make_reader
    from monitor.io.reader import RecordingReader
    src = next(p for p in RECORDINGS if p.stem == "two-screens")
    with open(src, "rb") as f:
        c = make_reader(f).get_summary().chunk_indexes[chunk]
    data = bytearray(src.read_bytes())
    mid = c.chunk_start_offset + c.chunk_length // 2
    data[mid:mid + 64] = bytes(b ^ 0x5A for b in data[mid:mid + 64])  # inside the compressed records
    bad = tmp_path / "damaged.mcap"
    bad.write_bytes(bytes(data))
    r = RecordingReader(bad)
    return bad, r, list(r), list(RecordingReader(src))


def test_a_damaged_chunk_is_skipped_the_chunks_after_it_replayed_on_any_jobs(tmp_path):
    bad, r, got, whole = _damaged(tmp_path, 4)
    assert r.complete and len(r.damaged) == 1 and "chunk at byte" in r.damaged[0] and r.damaged_bytes > 0
    assert 0 < len(whole) - len(got) < len(whole) / 5  # one chunk of ten lost, the ones after it read
    assert got[-1].log_time_ns == whole[-1].log_time_ns and {m.topic for m in got} == {m.topic for m in whole}
    runs = [subprocess.run([sys.executable, "-m", "replay", str(bad), "--json", "--quiet", "--jobs", jobs],
                           capture_output=True, text=True, timeout=120) for jobs in ("1", "2")]
    for run in runs:
        assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr
        assert "1 damaged chunk(s) skipped" in run.stderr and "the chunks after them replayed" in run.stderr
    assert runs[0].stdout == runs[1].stdout and runs[0].stdout
    text = subprocess.run([sys.executable, "-m", "replay", str(bad), "--quiet"], capture_output=True, text=True,
                          timeout=120)
    assert "complete, 1 DAMAGED CHUNK(S) SKIPPED" in text.stdout, text.stdout


def test_the_first_chunk_damaged_its_channels_come_from_the_summary(tmp_path):
    """The first chunk defines the channels; with it lost, the file's summary still names them."""
    from monitor.io.reader import RecordingReader
    bad, r, got, whole = _damaged(tmp_path, 0)
    assert r.complete and len(r.damaged) == 1 and r.unplaced == 0
    assert len(got) > len(whole) * 0.8 and all(m.topic for m in got)
    cut = tmp_path / "cut.mcap"  # the same, cut short: no summary, so no channel is known
    cut.write_bytes(bad.read_bytes()[: len(bad.read_bytes()) * 3 // 4])
    r = RecordingReader(cut)
    got = list(r)
    assert not r.complete and r.damaged and r.unplaced == len(got) > 0 and not any(m.topic for m in got)


def test_another_writers_lz4_chunk_damaged_or_a_bad_chunk_size_is_skipped_not_a_traceback(tmp_path):
    """Damage that is no zstd error: an LZ4 chunk (another writer's) that does not decompress (lz4's
    RuntimeError), and a chunk header whose uncompressed size had its high bit flipped (an OverflowError)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    from monitor.io.reader import RecordingReader
    src = next(p for p in RECORDINGS if p.stem == "two-screens")
    lz4 = tmp_path / "lz4.mcap"
    with open(lz4, "wb") as f:
        w = Writer(f, compression=CompressionType.LZ4, chunk_size=200_000)
        w.start()
        ids: dict[str, int] = {}
        for m in RecordingReader(src):
            if m.topic not in ids:
                ids[m.topic] = w.register_channel(m.topic, "json", 0)
            w.add_message(ids[m.topic], m.log_time_ns, m.data, m.log_time_ns)
        w.finish()
    with open(lz4, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    with open(src, "rb") as f:
        size_at = make_reader(f).get_summary().chunk_indexes[4].chunk_start_offset + 1 + 8 + 16 + 7  # the high
        # byte of the uncompressed size: after the opcode, the record length, the start and end times
    cases = {"lz4": (lz4, chunks[3].chunk_start_offset + chunks[3].chunk_length // 2, 16, 0x5A),
             "size": (src, size_at, 1, 0x80)}
    for name, (path, at, n, mask) in cases.items():
        data = bytearray(path.read_bytes())
        data[at:at + n] = bytes(b ^ mask for b in data[at:at + n])
        bad = tmp_path / f"{name}-damaged.mcap"
        bad.write_bytes(bytes(data))
        run = subprocess.run([sys.executable, "-m", "replay", str(bad), "--quiet"], capture_output=True, text=True,
                             timeout=120)
        assert run.returncode == 0 and "Traceback" not in run.stderr, (name, run.stderr)
        assert "1 DAMAGED CHUNK(S) SKIPPED" in run.stdout and "damaged chunk(s) skipped" in run.stdout, run.stdout


def test_a_file_cut_short_whose_channels_were_in_a_damaged_chunk_says_so(tmp_path):
    bad, _, _, _ = _damaged(tmp_path, 0)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bad.read_bytes()[: len(bad.read_bytes()) // 2])
    run = subprocess.run([sys.executable, "-m", "replay", str(cut), "--quiet"], capture_output=True, text=True,
                         timeout=120)
    last = run.stderr.strip().splitlines()[-1]
    assert run.returncode == 1 and "channels that only a damaged chunk defined" in last, run.stderr
    assert "damaged chunk(s) skipped" in run.stderr and "was cut short" in run.stderr


def test_one_flipped_bit_in_a_chunk_is_caught_by_its_crc_not_analysed(tmp_path):
    """A single bit flipped in a compressed chunk may still decompress (to other numbers, valid blocks):
    the chunk's CRC finds it, and that chunk is skipped instead of analysed."""
    from monitor.io.reader import RecordingReader
    two = next(p for p in RECORDINGS if p.stem == "two-screens")
    whole = sum(1 for _ in RecordingReader(two))
    data = bytearray(two.read_bytes())
    caught = 0
    for at in range(len(data) // 5, len(data) * 4 // 5, len(data) // 9):
        bad = bytearray(data)
        bad[at] ^= 0x04
        path = tmp_path / f"flip-{at}.mcap"
        path.write_bytes(bytes(bad))
        r = RecordingReader(path)
        got = sum(1 for _ in r)
        assert got <= whole
        if r.damaged:
            caught += 1
            assert got < whole
    assert caught >= 5  # every flip inside a chunk (the footer's summary records are not read)

LOCKED_STORE = """
import sys, threading
from monitor.errors import MonitorError
from monitor.io.replay import replay

class LockedStore:  # a program's own baselines store: in memory, behind a lock (cannot be pickled)
    def __init__(self):
        self.lock, self.baselines = threading.Lock(), {}
    def load(self, sid):
        with self.lock:
            return self.baselines.get(sid)
    def save(self, sid, baseline):
        with self.lock:
            self.baselines[sid] = baseline

try:
    replay([sys.argv[1]], baselines=LockedStore(), jobs=2)
except MonitorError as exc:
    sys.exit(f"error: {exc}")
"""


def test_a_job_whose_result_cannot_come_back_is_an_error_not_a_hang():
    two = next(p for p in RECORDINGS if p.stem == "two-screens")
    try:
        r = subprocess.run([sys.executable, "-c", LOCKED_STORE, str(two)], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("replay(jobs=2) waited for ever for a job that had ended")
    assert r.returncode == 1 and "ended without its result" in r.stderr and "--jobs 1" in r.stderr, r.stderr


def test_more_screens_than_a_pipeline_keeps_are_refused_as_in_one_process(tmp_path):
    import numpy as np

    from monitor.pipeline.core import MAX_SCREENS
    from monitor.records import CentroidBlock

    path = tmp_path / "crowd.mcap"
    with Recorder(path) as rec:
        for i in range(MAX_SCREENS + 20):
            b = CentroidBlock(f"c{i:05d}", 0, T0, 1000.0, np.zeros((6, 100)))
            rec.write(f"screens/{b.screen_id}/centroid", b.t0, encode(b, "json"), b.seq)
    one, many = replay([path]), replay([path], jobs=2)
    assert one.pipeline.rejected["too_many_screens"] == 20
    assert many.pipeline.rejected == one.pipeline.rejected and many.screen_ids == one.screen_ids
