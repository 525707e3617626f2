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

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, TypeVar

from ..diagnosis.estimator import Estimate, FitRequest, ModelEstimator
from ..dsp.window import WindowAmplitudes
from ..records import Output

if TYPE_CHECKING:
    from .diagnoser import Diagnosis
    from .screen import ScreenPipeline

__all__ = ["PendingHop", "judge_hops", "guarded"]

T = TypeVar("T")
log = logging.getLogger("monitor.pipeline")


@dataclass
class PendingHop:
    """A hop due: where its outputs go, its time (UNIX s) and its window's amplitudes."""

    out: list[Output]
    time: float
    amp: WindowAmplitudes


def judge_hops(estimator: ModelEstimator, screens: Sequence[ScreenPipeline], isolate: bool = False) -> set[str]:
    """Every pending hop of ``screens``: each screen's in turn, as block by block, and the n-th of every
    screen fitted together (:meth:`~monitor.diagnosis.estimator.ModelEstimator.fit_many`: the same numbers).

    With ``isolate``, a screen whose hop raises is logged, its pending hops dropped, the others judged on;
    returns the ids of those screens (without: the exception goes on)."""
    failed: set[str] = set()
    waiting = [s for s in screens if s.pending]
    while waiting:
        asked = [guarded(s, s.hop_request, isolate, failed) for s in waiting]
        fits = iter(estimator.fit_many([a for a in asked if isinstance(a, FitRequest)]))
        for s, a in zip(waiting, asked):
            est = next(fits) if isinstance(a, FitRequest) else None
            if a is not None:
                guarded(s, partial(_judged, s, a, est), isolate, failed)
        waiting = [s for s in waiting if s.pending and s.screen_id not in failed]
    return failed


def _judged(screen: ScreenPipeline, asked: FitRequest | Diagnosis, est: Estimate | None) -> None:
    """The screen's oldest hop judged: on its fit ``est`` if it asked for one, else the verdict it gave."""
    screen.hop_judged(screen.diagnoser.judge(est) if isinstance(asked, FitRequest) else asked)


def guarded(screen: ScreenPipeline, step: Callable[[], T], isolate: bool, failed: set[str]) -> T | None:
    """``step()``; with ``isolate``, an exception is logged and ``screen`` failed (its pending hops dropped)."""
    if not isolate:
        return step()
    try:
        return step()
    except Exception:  # noqa: BLE001 - one screen's bug must not cost the others their hops
        log.exception("%s: the analysis failed; its pending hops are dropped", screen.screen_id)
        screen.pending.clear()
        failed.add(screen.screen_id)
        return None
