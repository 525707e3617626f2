"""``monitor bench``'s batching figures, measured in the same run on the same in-memory data.

- the pipeline batched (each screen's blocks in runs of ``BATCH_BLOCKS``:
  :class:`~monitor.pipeline.batching.Batcher`, as replay does) against one block at a time, on
  pre-parsed simulated blocks of several screens interleaved as in a recording; CPU time of the
  pipeline only, and whether the two gave the same outputs;
- the Kalman smoothing as the pipeline runs it (:class:`~monitor.dsp.kalman.Resonator`: the
  steady-state filter over all six channels per ``lfilter`` call, per 100-sample block and in one
  call) against a plain per-sample filterpy ``KalmanFilter`` loop (``predict()``, ``update(y)``
  per sample and channel, as the filterpy docs show) with the same F, H, Q, R
  (:func:`~monitor.dsp.kalman.design`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..dsp.kalman import Resonator, design
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate_fleet
from ..pipeline.batching import BATCH_BLOCKS, Batcher
from ..pipeline.config import MonitorConfig
from ..pipeline.core import Pipeline
from ..errors import InvalidBlock
from ..records import Block, CentroidBlock, Output

__all__ = ["BatchReport", "bench_batching", "pipeline_costs", "smoothing_costs", "format_batching"]


@dataclass
class BatchReport:
    screens: int
    seconds: float
    blocks: int
    one_at_a_time: float  # pipeline CPU s, block by block
    batched: float  # pipeline CPU s, runs of BATCH_BLOCKS per screen
    same: bool  # the two gave the same outputs
    filterpy: float  # CPU s per sample and channel, filterpy's loop
    per_block: float  # the same, Resonator per 100-sample block of six channels
    one_call: float  # the same, Resonator over all the samples at once
    filterpy_samples: int  # samples per channel through the filterpy loop


def _repeated(fn: Callable[[], object], at_least_s: float = 0.2) -> float:
    """CPU s of one ``fn()``, from as many calls (one at least) as take ``at_least_s``."""
    n, used = 0, 0.0
    while n == 0 or used < at_least_s:
        t = time.process_time()
        fn()
        used += time.process_time() - t
        n += 1
    return used / n


def pipeline_costs(blocks: list[Block], size: int = BATCH_BLOCKS, repeats: int = 2) -> tuple[float, float, bool]:
    """(CPU s block by block, CPU s batched, the same outputs) of a fresh pipeline on ``blocks``; the
    best of ``repeats`` runs of each, taken in turn (the first run pays for the caches)."""
    def one_by_one() -> list[list[Output]]:
        p = Pipeline(MonitorConfig())
        return [p.update(b) for b in blocks]

    def batched() -> list[list[Output] | InvalidBlock]:
        batcher: Batcher[int] = Batcher(Pipeline(MonitorConfig()), size)
        done = [d for i, b in enumerate(blocks) for d in batcher.add(b, i)] + batcher.flush()
        return [r for _, r in sorted(done, key=lambda d: d[0])]

    t_one, t_many = [], []
    ref, got = [], []
    for _ in range(repeats):
        t = time.process_time()
        ref = one_by_one()
        t_one.append(time.process_time() - t)
        t = time.process_time()
        got = batched()
        t_many.append(time.process_time() - t)
    same = [[o.to_dict() for o in r] for r in ref] == \
           [[o.to_dict() for o in r] if isinstance(r, list) else r for r in got]
    return min(t_one), min(t_many), same


def smoothing_costs(y: np.ndarray, res: Resonator, filterpy_n: int) -> tuple[float, float, float]:
    """CPU s per sample and channel: filterpy's loop (first ``filterpy_n`` samples), the Resonator per
    100-sample block, and in one call, on the six channels ``y`` (6, n)."""
    def filterpy_loop() -> np.ndarray:
        out = np.empty((y.shape[0], filterpy_n), complex)
        for ch in range(y.shape[0]):
            kf = design(res.f0_hz, res.fs, res.q)
            for k in range(filterpy_n):
                kf.predict()
                kf.update(y[ch, k])
                out[ch, k] = kf.x[0, 0] + 1j * kf.x[1, 0]
        return out

    def per_block() -> None:
        state = None
        for k in range(0, y.shape[1], 100):
            _, state = res.run(y[:, k:k + 100], state)

    slow = _repeated(filterpy_loop, 0.0) / (y.shape[0] * filterpy_n)
    return slow, _repeated(per_block) / y.size, _repeated(lambda: res.run(y, None)) / y.size


def bench_batching(model: ScreenModel, screens: int = 8, seconds: float = 30.0,
                   filterpy_s: float = 1.0) -> BatchReport:
    """Simulate ``screens`` × ``seconds`` (one with a B fault) and measure both comparisons on them."""
    scenarios = [Scenario(screen_id=f"b{i:02d}", duration_s=seconds, seed=i,
                          fault_group="B" if i == 0 else None, fault_health=0.6 if i == 0 else 1.0,
                          onset_s=seconds / 2) for i in range(screens)]
    blocks = list(simulate_fleet(model, scenarios))
    t_one, t_many, same = pipeline_costs(blocks)
    first = [b for b in blocks if b.screen_id == scenarios[0].screen_id and isinstance(b, CentroidBlock)]
    y = np.concatenate([b.data for b in first], axis=1)
    cfg = MonitorConfig()
    res = Resonator(cfg.screen.drive_hz, first[0].fs, cfg.pipeline.kalman_bandwidth_hz)
    n = min(y.shape[1], int(filterpy_s * first[0].fs))
    slow, block, call = smoothing_costs(y, res, n)
    return BatchReport(screens, seconds, len(blocks), t_one, t_many, same, slow, block, call, n)


def format_batching(r: BatchReport) -> list[str]:
    us = 1e6
    return [
        f"\nbatching: {r.screens} screens x {r.seconds:g} s of pre-parsed blocks ({r.blocks} blocks), pipeline only",
        f"  one block at a time  {r.one_at_a_time:6.2f} s CPU",
        f"  batched ({BATCH_BLOCKS} a screen) {r.batched:6.2f} s CPU   = {r.one_at_a_time / r.batched:.1f}x faster, "
        f"{'the same' if r.same else 'DIFFERENT'} outputs",
        f"smoothing: 6 channels at 1 kHz, CPU per sample and channel (filterpy loop over {r.filterpy_samples} samples)",
        f"  filterpy KalmanFilter predict/update loop  {r.filterpy * us:9.3f} us",
        f"  Resonator, one lfilter per 100-sample block {r.per_block * us:8.4f} us   = {r.filterpy / r.per_block:7.0f}x faster",
        f"  Resonator, all {r.seconds:g} s in one call  {r.one_call * us:12.4f} us   = {r.filterpy / r.one_call:7.0f}x faster",
    ]
