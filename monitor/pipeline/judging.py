"""The hops of many screens judged together: each screen's in turn, the n-th of every screen fitted at once.

A :class:`~monitor.pipeline.screen.ScreenPipeline` whose blocks were analysed with
``defer`` holds its hops due as :class:`PendingHop` (the window's amplitudes, the
block outputs they belong to). :func:`judge_hops` asks each screen for its oldest
hop's fit, makes all of them in one
:meth:`~monitor.diagnosis.estimator.ModelEstimator.fit_many` (the same numbers as
one by one), hands each screen its verdict, and goes round again until none is
left. A screen's next fit starts from its last, and its commissioning may end at
any hop, so a screen's hops are always judged in order, one per round.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..diagnosis.estimator import FitRequest, ModelEstimator
from ..dsp.window import WindowAmplitudes
from ..records import Output

if TYPE_CHECKING:
    from .screen import ScreenPipeline

__all__ = ["PendingHop", "judge_hops"]


@dataclass
class PendingHop:
    """A hop due: where its outputs go, its time (UNIX s) and its window's amplitudes."""

    out: list[Output]
    time: float
    amp: WindowAmplitudes


def judge_hops(estimator: ModelEstimator, screens: Sequence[ScreenPipeline]) -> None:
    """Every pending hop of ``screens``: each screen's in turn, as block by block, and the n-th of every
    screen fitted together (:meth:`~monitor.diagnosis.estimator.ModelEstimator.fit_many`: the same numbers)."""
    waiting = [s for s in screens if s.pending]
    while waiting:
        asked = [s.hop_request() for s in waiting]
        fits = iter(estimator.fit_many([a for a in asked if isinstance(a, FitRequest)]))
        for s, a in zip(waiting, asked):
            s.hop_judged(s.diagnoser.judge(next(fits)) if isinstance(a, FitRequest) else a)
        waiting = [s for s in waiting if s.pending]
