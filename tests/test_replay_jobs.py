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


def test_a_corrupt_chunk_is_a_warning_not_a_traceback_on_any_jobs(tmp_path):
    two = next(p for p in RECORDINGS if p.stem == "two-screens")
    data = bytearray(two.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(b ^ 0x5A for b in data[mid:mid + 64])  # inside a compressed chunk
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(data))
    runs = [subprocess.run([sys.executable, "-m", "replay", str(bad), "--json", "--quiet", "--jobs", jobs],
                           capture_output=True, text=True, timeout=120) for jobs in ("1", "2")]
    for r in runs:
        assert r.returncode == 0 and "Traceback" not in r.stderr and "was cut short" in r.stderr, r.stderr
    assert runs[0].stdout == runs[1].stdout and runs[0].stdout



def test_one_flipped_bit_in_a_chunk_is_caught_by_its_crc_not_analysed(tmp_path):
    """A single bit flipped in a compressed chunk may still decompress (to other numbers, valid blocks):
    the chunk's CRC finds it, and the replay stops there with a warning instead of analysing them."""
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
        if not r.complete:
            caught += 1
            assert got < whole and r.error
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
