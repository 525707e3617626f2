"""The two small protocols of the pipeline layer.

:class:`Stage` is what every per-screen stage offers (after river's
``learn_one``/``predict_one`` pair, reduced to update/get/reset): ``update``
advances it by one input and returns its output, ``get`` reads its current
value without changing it, ``reset`` forgets the signal (a gap, a resync, a new
sampling rate). Settings are given at construction and never change; the state
is the stage's own.

:class:`BaselineStore` is where learned baselines are kept between runs; the
pipeline only calls it, the files are :mod:`monitor.io.baseline_store`'s.
"""

from __future__ import annotations

from typing import Protocol, TypeVar

from ..diagnosis.baseline import Baseline

__all__ = ["Stage", "BaselineStore"]

In_contra = TypeVar("In_contra", contravariant=True)
Out_co = TypeVar("Out_co", covariant=True)


class Stage(Protocol[In_contra, Out_co]):
    """One per-screen step of the pipeline."""

    def update(self, x: In_contra, /) -> Out_co:
        """Advance by one input; returns this step's output."""
        ...

    def get(self) -> object:
        """The stage's current value (no side effects)."""
        ...

    def reset(self) -> None:
        """Forget the signal (the settings stay)."""
        ...


class BaselineStore(Protocol):
    """Learned baselines by screen id (``load`` returns None when there is none, and raises ``OSError``
    when the store cannot be read now: the screen's blocks are refused until it can)."""

    def load(self, screen_id: str) -> Baseline | None: ...

    def save(self, screen_id: str, baseline: Baseline) -> None: ...
