"""``monitor bench``'s encoding figures: JSON beside protobuf, measured in the same run.

- decoding one block into numpy (the codec's own parse, validation included);
- replay as a user runs it: ``python -m replay FILE --quiet`` as a subprocess (start-up, imports,
  reading, decoding, the pipeline), on the same simulated data written in each encoding, the two
  encodings' runs taken in turn;
- replay against its floor, in a fresh process of its own (spawned): wall time of reading the file and decoding every block
  into numpy on one core (:func:`read_and_decode`, what any consumer of the recording must spend)
  beside wall time of the whole replay of the same file, in one process and in one job per core
  (``replay(jobs=...)``), the three taken in turn.

This machine's speed drifts from one second to the next (it is shared), so each comparison is made
pair by pair: every round times the things compared back to back, a round's ratio is taken, and the
median over ``repeats`` rounds is printed (the times printed are medians too).
"""

from __future__ import annotations

import multiprocessing as mp
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from ..io.codec import ENCODINGS, block_encoding, encode, parse
from ..io.reader import RecordingReader
from ..io.replay import carries_blocks, replay
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate
from .argtypes import cores
from .simulate import write_simulation

__all__ = ["EncodingReport", "bench_encodings", "decode_costs", "replay_processes", "format_encodings",
           "read_and_decode", "replay_floor"]


@dataclass
class EncodingReport:
    block: int  # samples per channel of the decoded block
    decode: dict[str, tuple[int, float]]  # encoding: (payload bytes, s per decode)
    screens: int
    seconds: float
    replay: dict[str, tuple[float, float, int]]  # encoding: (wall s, CPU s, file bytes)
    floor: dict[str, tuple[float, float, float, int]]  # encoding: (read-and-decode wall s, replay and replay in
    # jobs ÷ it, blocks)
    replay_ratio: tuple[float, float]  # json ÷ protobuf, wall and CPU (medians of each round's)
    floor_ratio: float  # json ÷ protobuf floor (median of each round's)
    jobs: int = 1
    repeats: int = 1  # rounds; the figures are their medians


def decode_costs(model: ScreenModel, n: int = 100, repeats: int = 2000) -> dict[str, tuple[int, float]]:
    """(bytes, s per decode into numpy) of one simulated n-sample block in each encoding."""
    block = next(iter(simulate(model, Scenario(duration_s=n / 1000.0, block=n, t0=1765000000.0))))
    out = {}
    for enc in ENCODINGS:
        payload = encode(block, enc)
        parse("centroid", payload, enc)
        t = time.perf_counter()
        for _ in range(repeats):
            parse("centroid", payload, enc)
        out[enc] = (len(payload), (time.perf_counter() - t) / repeats)
    return out


def read_and_decode(path: Path) -> int:
    """Read a recording and decode each of its blocks into numpy, nothing more; returns the blocks."""
    n = 0
    for msg in RecordingReader(path):
        leaf = msg.topic.rsplit("/", 1)[-1]
        if carries_blocks(leaf, msg.schema, msg.encoding):
            parse(leaf, msg.data, block_encoding(msg.encoding))
            n += 1
    return n


def replay_floor(paths: dict[str, Path], repeats: int, jobs: int) -> tuple[
        dict[str, tuple[float, float, float, int]], float]:
    """Per encoding's file, medians over ``repeats`` rounds of: :func:`read_and_decode` (wall s), replay's
    and replay in ``jobs`` jobs' ratios to it (each round's own floor); and the blocks. With them the
    median of each round's json ÷ protobuf floor."""
    blocks = {enc: read_and_decode(path) for enc, path in paths.items()}  # also warms the files' pages
    rounds: dict[str, list[tuple[float, ...]]] = {enc: [] for enc in paths}
    for _ in range(repeats):
        for enc, path in paths.items():
            floor, one, many = (_wall(run) for run in (lambda: read_and_decode(path), lambda: replay([path]),
                                                        lambda: replay([path], jobs=jobs)))
            rounds[enc].append((floor, one / floor, many / floor))
    floors = {enc: _medians(got) for enc, got in rounds.items()}
    return {enc: (floor, one, many, blocks[enc]) for enc, (floor, one, many) in floors.items()}, _ratio(rounds, 0)


def _wall(run: Callable[[], object]) -> float:
    t = time.perf_counter()
    run()
    return time.perf_counter() - t


def _medians(rounds: list[tuple[float, ...]]) -> tuple[float, ...]:
    """Each column's median over the rounds.

    >>> _medians([(1.0, 4.0), (3.0, 6.0), (2.0, 5.0)])
    (2.0, 5.0)
    """
    return tuple(statistics.median(col) for col in zip(*rounds))


def _ratio(rounds: dict[str, list[tuple[float, ...]]], col: int) -> float:
    """The median of each round's json ÷ protobuf in column ``col`` (not a ratio of medians).

    >>> _ratio({"json": [(2.0,), (9.0,), (3.0,)], "protobuf": [(1.0,), (3.0,), (3.0,)]}, 0)
    2.0
    """
    return statistics.median(j[col] / b[col] for j, b in zip(rounds["json"], rounds["protobuf"]))


def replay_processes(paths: dict[str, Path], repeats: int) -> tuple[
        dict[str, tuple[float, float, int]], tuple[float, float]]:
    """(median wall s, median CPU s, file bytes) of ``python -m replay PATH --quiet`` for each encoding's
    file, the encodings' runs in turn ``repeats`` times; with them the medians of each round's
    json ÷ protobuf wall and CPU times."""
    runs: dict[str, list[tuple[float, ...]]] = {enc: [] for enc in paths}
    for _ in range(repeats):
        for enc, path in paths.items():
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall = _wall(lambda: subprocess.run([sys.executable, "-m", "replay", str(path), "--quiet"], check=True,
                                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            runs[enc].append((wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime))
    wall_cpu = {enc: _medians(got) for enc, got in runs.items()}
    return ({enc: (wall, cpu, paths[enc].stat().st_size) for enc, (wall, cpu) in wall_cpu.items()},
            (_ratio(runs, 0), _ratio(runs, 1)))


def bench_encodings(model: ScreenModel, screens: int, seconds: float, repeats: int = 5) -> EncodingReport:
    """Both figures; the replayed data: ``screens`` simulated screens of ``seconds`` each."""
    scenarios = [Scenario(screen_id=f"e{i}", duration_s=seconds, seed=i, t0=1765000000.0, fault_group="B",
                          fault_health=0.65, onset_s=seconds / 2) for i in range(screens)]
    with tempfile.TemporaryDirectory() as tmp:
        paths = {enc: Path(tmp) / f"{enc}.mcap" for enc in ENCODINGS}
        for enc, path in paths.items():
            write_simulation(model, scenarios, path, encoding=enc)
        replayed, replay_ratio = replay_processes(paths, repeats)
        jobs = cores()
        # in a fresh interpreter, as a user's replay starts: jobs forked from this process (by now holding the
        # daemon figure's Zenoh session and the simulated data) ran at 1.96x the floor, against 1.51x from a fresh one
        with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as fresh:
            floor, floor_ratio = fresh.submit(replay_floor, paths, repeats, jobs).result()
    return EncodingReport(100, decode_costs(model), screens, seconds, replayed, floor, replay_ratio, floor_ratio,
                          jobs, repeats)


def format_encodings(r: EncodingReport) -> list[str]:
    """The report's lines; the ratios are the medians of each round's, not ratios of medians.

    >>> replayed = {"json": (1.9, 2.7, 36_000_000), "protobuf": (1.7, 2.4, 28_000_000)}
    >>> floor = {"json": (0.6, 2.5, 1.7, 12000), "protobuf": (0.4, 3.2, 2.0, 12000)}
    >>> decode = {"json": (8000, 36e-6), "protobuf": (2400, 26e-6)}
    >>> r = EncodingReport(100, decode, 2, 600.0, replayed, floor, (1.1, 1.2), 1.4, 2, 5)
    >>> for line in format_encodings(r)[-3:]:
    ...     print(line)
      json       12000 blocks  floor  0.60 s  replay 2.50x  2 jobs 1.70x the floor
      protobuf   12000 blocks  floor  0.40 s  replay 3.20x  2 jobs 2.00x the floor
      the floors: protobuf's 1.40x faster than json's (each round's ratio)
    """
    lines = [f"\nencodings: one {r.block}-sample CentroidBlock decoded into numpy (validation included)"]
    lines += [f"  {enc:9} {size:6d} bytes  {1e6 * s:6.1f} us" for enc, (size, s) in r.decode.items()]
    lines.append(f"replay, whole process (python -m replay FILE), {r.screens} screens x {r.seconds:g} s, "
                 f"the same data in each encoding; medians of {r.repeats} rounds")
    lines += [f"  {enc:9} {wall:6.2f} s wall  {used:6.2f} s CPU  {size / 1e6:6.2f} MB file"
              for enc, (wall, used, size) in r.replay.items()]
    wall, cpu = r.replay_ratio
    lines.append(f"  protobuf vs json: {wall:.2f}x faster by wall time, {cpu:.2f}x by CPU (each round's ratio)")
    lines.append("replay against its floor (reading the file and decoding every block into numpy on one core), "
                 f"wall, in a fresh process; replay in one process and in {r.jobs} jobs; each round's ratio to its own "
                 f"floor, medians of {r.repeats} rounds")
    lines += [f"  {enc:9} {blocks:6d} blocks  floor {floor:5.2f} s  replay {one:4.2f}x  {r.jobs} jobs {many:4.2f}x "
              "the floor" for enc, (floor, one, many, blocks) in r.floor.items()]
    lines.append(f"  the floors: protobuf's {r.floor_ratio:.2f}x faster than json's (each round's ratio)")
    return lines
