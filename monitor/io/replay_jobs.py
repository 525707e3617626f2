"""Replay on every core: the screens of a recording shared out among processes (``replay(jobs=N)``).

Screens are independent, so a replay splits by screen: a plan (:func:`plan`) gives each screen
to one of N jobs, balancing the blocks each job analyses (from the files' MCAP summaries; a
screen they do not count, as in a file cut short, goes by
:func:`worker_of`). Each job is a forked process that reads every file, skips
the other jobs' messages before decoding them and replays its own screens
(:func:`~monitor.io.replay.replay_share`); the results come back and are merged: the pipelines'
screens and refusal counts, the files' block counts, and the outputs in the recording's order,
so the result is the one a single process gives. Messages without a screen id in their topic are
the first job's. Progress (bytes read, the file being read) is the slowest job's. A recording of
more screens than one pipeline keeps (``MAX_SCREENS``, as its summaries count them) replays in one
process, which refuses the same ones.
"""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import queue
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from ..errors import RecordingError
from ..pipeline.config import MonitorConfig
from ..pipeline.core import MAX_SCREENS
from ..pipeline.stage import BaselineStore
from .replay import BLOCK_SCHEMAS, Progress, ReplayResult, collect, replay, replay_share

__all__ = ["replay_jobs", "plan", "Share", "worker_of"]


def worker_of(screen_id: str, workers: int) -> int:
    """Which of ``workers`` jobs (0-based) replays ``screen_id``, a screen the plan does not know: a BLAKE2
    hash of the id, modulo, the same on every machine and run, and well mixed."""
    if workers <= 1:
        return 0
    return int.from_bytes(hashlib.blake2b(screen_id.encode(), digest_size=8).digest(), "little") % workers


def _counts(path: Path) -> dict[str, int]:
    """Blocks per screen, from a file's MCAP summary ({} when it has none: cut short, or not MCAP)."""
    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # noqa: BLE001 - the replay itself reports what is wrong with the file
        return {}
    if summary is None or summary.statistics is None:
        return {}
    counts: dict[str, int] = {}
    for cid, n in summary.statistics.channel_message_counts.items():
        ch = summary.channels.get(cid)
        parts = ch.topic.rsplit("/", 2) if ch is not None else []
        if len(parts) == 3 and parts[-1] in BLOCK_SCHEMAS:
            counts[parts[1]] = counts.get(parts[1], 0) + n
    return counts


def plan(per_file: Sequence[dict[str, int]], jobs: int) -> dict[str, int]:
    """Screen → job, from blocks per screen of each file: the most blocks first, each to the job with
    the fewest so far.

    >>> plan([{"a": 10, "b": 4}, {"a": 10, "c": 5, "d": 5}], 2)
    {'a': 0, 'c': 1, 'd': 1, 'b': 1}
    """
    counts: dict[str, int] = {}
    for file_counts in per_file:
        for sid, n in file_counts.items():
            counts[sid] = counts.get(sid, 0) + n
    load, out = [0] * jobs, {}
    for sid, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        k = min(range(jobs), key=lambda j: load[j])
        out[sid], load[k] = k, load[k] + n
    return out


class Share:
    """Whether job ``k`` of ``jobs`` replays the screen of a topic (None: a topic without one)."""

    def __init__(self, planned: dict[str, int], k: int, jobs: int):
        self.planned, self.k, self.jobs = planned, k, jobs

    def __call__(self, sid: str | None) -> bool:
        if sid is None:
            return self.k == 0
        k = self.planned.get(sid)
        if k is None:  # a screen the summaries did not count: by its hash, worked out once
            k = self.planned[sid] = worker_of(sid, self.jobs)
        return k == self.k


@dataclass(frozen=True)
class _Read:
    """A job's progress: bytes of all the files read, index of the file being read."""

    done: int
    index: int


def _job(k: int, share: Share, args: tuple[Any, ...], show: bool, out: Any) -> None:
    """One job, in its own process: replay its share, send (k, result) or (k, the exception) back, and
    with ``show`` (k, :class:`_Read`) as it goes (every file's end among them)."""
    names = [Path(p).name for p in args[0]]

    def progress(done: int, total: int, name: str) -> None:
        out.put((k, _Read(done, names.index(name) if name in names else 0)))

    try:
        paths, config, baselines, batch = args
        out.put((k, replay_share(paths, config, None, None, progress if show else None, baselines, batch, share)))
    except BaseException as exc:  # noqa: BLE001 - the parent raises it
        out.put((k, exc))


def replay_jobs(paths: Sequence[str | Path], config: MonitorConfig | None, progress: Progress | None,
                baselines: BaselineStore | None, batch: int, jobs: int) -> ReplayResult:
    """:func:`~monitor.io.replay.replay` of ``paths`` in ``jobs`` processes (see the module)."""
    counts = [_counts(Path(p)) for p in paths]
    planned = plan(counts, jobs)
    if all(counts):
        jobs = min(jobs, len(planned))  # every screen known: no job without one
    if len(planned) > MAX_SCREENS:
        jobs = 1  # one pipeline refuses the screens beyond MAX_SCREENS, by first sight: so must this replay
    if jobs <= 1:
        return replay(paths, config, None, None, progress, baselines, batch)
    ctx: Any = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")  # fork: no re-import
    out = ctx.Queue()
    procs = [ctx.Process(target=_job, args=(k, Share(planned, k, jobs), (list(paths), config, baselines, batch),
                                            progress is not None, out), daemon=True) for k in range(jobs)]
    for p in procs:
        p.start()
    try:
        got = _gather(procs, out, progress, [Path(p) for p in paths])
    finally:
        for p in procs:
            p.join(5.0)
            if p.exitcode is None:
                p.kill()
    for part in got.values():
        if isinstance(part, BaseException):
            raise part
    return _merge([got[k] for k in range(jobs)])


def _gather(procs: list[Any], out: Any, progress: Progress | None, paths: list[Path]) -> dict[int, Any]:
    """Every job's result (or exception), showing the slowest job's progress meanwhile."""
    jobs, total = len(procs), sum(p.stat().st_size for p in paths)
    got: dict[int, Any] = {}
    reads = [_Read(0, 0)] * jobs
    ended: set[int] = set()  # jobs seen ended without their result at the last empty look
    while len(got) < jobs:
        try:
            k, part = out.get(timeout=0.2)
        except queue.Empty:
            now = {k for k, p in enumerate(procs) if k not in got and p.exitcode is not None}
            lost, ended = ended & now, now
            if lost:  # ended, and nothing came since: the result is not coming
                k = min(lost)
                raise RecordingError(f"replay job {k + 1} of {jobs} ended without its result (exit code "
                                     f"{procs[k].exitcode}: out of memory, or a result that cannot be pickled, "
                                     "e.g. a baselines store holding a lock); try --jobs 1") from None
            continue
        if not isinstance(part, _Read):
            got[k] = part
        elif progress is not None:
            reads[k] = part
            slowest = min(reads, key=lambda r: (r.done, r.index))
            progress(slowest.done, total, paths[slowest.index].name)
    return got


def _merge(parts: list[tuple[ReplayResult, Any]]) -> ReplayResult:
    """One result of the jobs' (each screen from the job that replayed it)."""
    first = parts[0][0]
    for res, _ in parts[1:]:
        first.pipeline.adopt(res.pipeline)
        for mine, theirs in zip(first.files, res.files):
            mine.blocks += theirs.blocks
    return collect(first, [done for _, done in parts])
