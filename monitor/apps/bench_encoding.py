"""``monitor bench``'s encoding figures: JSON beside protobuf, measured in the same run.

- decoding one block into numpy (the codec's own parse, validation included);
- replay as a user runs it: ``python -m replay FILE --quiet`` as a subprocess (start-up, imports,
  reading, decoding, the pipeline), on the same simulated data written in each encoding; wall and
  CPU time, best of ``repeats`` runs taken in turn;
- replay against its floor, in this process: wall time of reading the file and decoding every block
  into numpy on one core (:func:`read_and_decode`, what any consumer of the recording must spend)
  beside wall time of the whole replay of the same file, in one process and in one job per core
  (``replay(jobs=...)``), best of ``repeats`` each, in turn.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ..io.codec import ENCODINGS, block_encoding, encode, parse
from ..io.reader import RecordingReader
from ..io.replay import BLOCK_SCHEMAS, replay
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
    floor: dict[str, tuple[float, float, float, int]]  # encoding: (read-and-decode, replay, replay in jobs: wall s; blocks)
    jobs: int = 1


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
        if msg.schema in BLOCK_SCHEMAS.get(leaf, ()):
            parse(leaf, msg.data, block_encoding(msg.encoding))
            n += 1
    return n


def replay_floor(paths: dict[str, Path], repeats: int, jobs: int) -> dict[str, tuple[float, float, float, int]]:
    """Per encoding's file, best wall s of: :func:`read_and_decode`, replay, replay in ``jobs`` jobs; blocks."""
    blocks = {enc: read_and_decode(path) for enc, path in paths.items()}  # also warms the files' pages
    best: dict[str, list[float]] = {enc: [float("inf")] * 3 for enc in paths}
    for _ in range(repeats):
        for enc, path in paths.items():
            for i, run in enumerate((lambda: read_and_decode(path), lambda: replay([path]),
                                     lambda: replay([path], jobs=jobs))):
                t = time.perf_counter()
                run()
                best[enc][i] = min(best[enc][i], time.perf_counter() - t)
    return {enc: (floor, one, many, blocks[enc]) for enc, (floor, one, many) in best.items()}


def replay_processes(paths: dict[str, Path], repeats: int) -> dict[str, tuple[float, float, int]]:
    """(best wall s, its CPU s, file bytes) of ``python -m replay PATH --quiet`` for each encoding's file."""
    best: dict[str, tuple[float, float, int]] = {}
    for _ in range(repeats):
        for enc, path in paths.items():
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "replay", str(path), "--quiet"], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wall = time.perf_counter() - t
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            used = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
            if enc not in best or wall < best[enc][0]:
                best[enc] = (wall, used, path.stat().st_size)
    return best


def bench_encodings(model: ScreenModel, screens: int, seconds: float, repeats: int = 2) -> EncodingReport:
    """Both figures; the replayed data: ``screens`` simulated screens of ``seconds`` each."""
    scenarios = [Scenario(screen_id=f"e{i}", duration_s=seconds, seed=i, t0=1765000000.0, fault_group="B",
                          fault_health=0.65, onset_s=seconds / 2) for i in range(screens)]
    with tempfile.TemporaryDirectory() as tmp:
        paths = {enc: Path(tmp) / f"{enc}.mcap" for enc in ENCODINGS}
        for enc, path in paths.items():
            write_simulation(model, scenarios, path, encoding=enc)
        replayed = replay_processes(paths, repeats)
        jobs = cores()
        floor = replay_floor(paths, repeats, jobs)
    return EncodingReport(100, decode_costs(model), screens, seconds, replayed, floor, jobs)


def format_encodings(r: EncodingReport) -> list[str]:
    lines = [f"\nencodings: one {r.block}-sample CentroidBlock decoded into numpy (validation included)"]
    lines += [f"  {enc:9} {size:6d} bytes  {1e6 * s:6.1f} us" for enc, (size, s) in r.decode.items()]
    lines.append(f"replay, whole process (python -m replay FILE), {r.screens} screens x {r.seconds:g} s, "
                 "the same data in each encoding")
    lines += [f"  {enc:9} {wall:6.2f} s wall  {used:6.2f} s CPU  {size / 1e6:6.2f} MB file"
              for enc, (wall, used, size) in r.replay.items()]
    (jw, jc, _), (pw, pc, _) = r.replay["json"], r.replay["protobuf"]
    lines.append(f"  protobuf vs json: {jw / pw:.2f}x faster by wall time, {jc / pc:.2f}x by CPU")
    lines.append("replay against its floor (reading the file and decoding every block into numpy on one core), "
                 f"wall, in process; replay in one process and in {r.jobs} jobs")
    lines += [f"  {enc:9} {blocks:6d} blocks  floor {floor:5.2f} s  replay {one:5.2f} s = {one / floor:4.2f}x  "
              f"{r.jobs} jobs {many:5.2f} s = {many / floor:4.2f}x the floor"
              for enc, (floor, one, many, blocks) in r.floor.items()]
    (jf, _, jm, _), (pf, _, pm, _) = r.floor["json"], r.floor["protobuf"]
    lines.append(f"  in process, {r.jobs} jobs: protobuf vs json {jm / pm:.2f}x faster; the floors: {jf / pf:.2f}x")
    return lines
