"""``python -m monitor bench``: CPU cost figures (printed, never asserted)."""

from __future__ import annotations

import time

from .model import ScreenModel
from .scenario import Scenario
from .simulator import simulate


def cpu(fn) -> float:
    """Process CPU seconds spent in ``fn()``."""
    t = time.process_time()
    fn()
    return time.process_time() - t


def bench_simulator(model: ScreenModel, seconds: float = 60.0) -> list[tuple[str, float]]:
    """CPU seconds to simulate ``seconds`` of one screen at 1 kHz, for three kinds of scenario."""
    cases = {
        "steady, noise": Scenario(duration_s=seconds),
        "step fault B:0.65": Scenario(duration_s=seconds, fault_group="B", fault_health=0.65, onset_s=seconds / 2),
        "degrading + load drift": Scenario(duration_s=seconds, fault_group="C", fault_health=0.3,
                                           degrade=(0, seconds), load_drift=0.1),
    }
    return [(name, cpu(lambda sc=sc: sum(1 for _ in simulate(model, sc)))) for name, sc in cases.items()]


def run(args) -> int:
    model = ScreenModel()
    print(f"simulator: {args.seconds:g} s of one screen at 1 kHz (Newmark-beta, 4 substeps)")
    for name, s in bench_simulator(model, args.seconds):
        print(f"  {name:26} {s:6.3f} s CPU   ({args.seconds / s:7.0f}x real time)")
    return 0
