"""Load shedding: under sustained overload a daemon analyses a subset of its screens whole, in turns,
rather than every screen in pieces.

When blocks come faster than the worker can analyse them, the queue fills and blocks are dropped on
every screen alike; with one block in ten lost, no screen gets a whole window and no features come out
at all. A :class:`Shedder` instead keeps a fraction ``keep`` of the screens and turns the others'
blocks away at the door, before they are queued or decoded (counted as shed). Screens ``never`` names
(``monitor run --never-shed``: those a plant cannot be without), those in ``protected`` (the daemon
puts there those with an active spring fault) and those in ``commissioning`` (a commissioning an operator
asked for, ``monitor commission``, until it ends: in turns it would collect its steady running only a
turn at a time, each turn's first window lost to the restart, and shed in a fixed subset never) are
always kept.

The others take turns (``turn_s``, ``monitor run --shed-turn-s``), as a multiplexed condition-monitoring
system scans its channels: each screen's :func:`rank` (a hash of its id, in [0, 1)) plus a phase that
goes round once every ``turn_s / keep`` seconds, modulo 1, is its :meth:`Shedder.priority`; a screen is
kept while that is under ``keep``. So the kept screens stay ``keep`` of the fleet at every moment, and
each is analysed ``turn_s`` whole seconds in every ``turn_s / keep`` (a spring fault is alerted once its
turn has filled a window and passed the alert's on-delay): no screen goes unwatched for the whole of an overload, and a
fault found in a turn protects its screen from then on. ``turn_s`` 0: a fixed subset, the same screens
shed on every run and machine.

Once a second :meth:`Shedder.update` looks at the worker's figures (:class:`Load`). A second is
overloaded when blocks were dropped on a full queue, or the oldest queued block is older than
``high_s`` and not getting younger (the worker is not catching up); calm when the queue is younger
than ``low_s`` and nothing was dropped. After ``sustain`` overloaded seconds without a calm one (nor
``sustain`` seconds in a row that are not overloaded),
``keep`` is cut to what the worker was measured to manage: ``cut_margin`` × the blocks
it handles per busy second ÷ the blocks offered per second (or the kept screens' own pace, if more
came than got through), and at least by ``1 - min_cut``. A burst
the worker works off (a restart under a running fleet) is never an overload. After ``calm_s`` with the
queue younger than ``low_s`` and nothing dropped, ``keep`` is raised to what the same measurement
with ``margin`` allows (all screens when nothing comes) if that is ``min_raise`` more, never by
guessing, so the subset does not flap. A cut aims lower than a raise: its measurement, made while
blocks are dropped, sees screens whose gaps leave no windows to fit, and so a worker faster than it is
with whole screens (at 1,000 screens a cut to 0.8 of it was followed by a second, 46 s later, that
measured a third less); the raise after the calm measures whole screens and takes back what the cut
took too many.

>>> s = Shedder(ShedSettings(sustain=2))
>>> busy = Load(dt=1.0, offered=2000, handled=1000, busy_s=1.0, dropped=50, backlog_s=3.0)
>>> s.update(busy), s.keep            # one overloaded second: not yet
(False, 1.0)
>>> s.update(busy), round(s.keep, 2)  # sustained: cut to 0.6 x 1000 / 2000
(True, 0.3)
>>> kept = [f"s{i}" for i in range(1000) if s.keeps(f"s{i}")]
>>> 250 < len(kept) < 350, all(rank(i) < s.keep for i in kept)
(True, True)
>>> calm = Load(dt=1.0, offered=0, handled=0, busy_s=0.0, dropped=0, backlog_s=0.0)
>>> [s.update(calm) for _ in range(10)][-1], s.keep  # nothing comes for calm_s: every screen again
(True, 1.0)
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["rank", "ShedSettings", "Load", "Shedder"]

_RANKS_KEPT = 8192  # screen ids whose rank is remembered (the callback asks for every block)


def rank(screen_id: str) -> float:
    """The screen's place in the shedding order, in [0, 1): a hash of its id, unrelated to the workers' split.

    >>> rank("north-1") == rank("north-1"), 0 <= rank("x") < 1
    (True, True)
    """
    digest = hashlib.blake2b(screen_id.encode(), digest_size=8, person=b"monitor-shed").digest()
    return int.from_bytes(digest, "big") / 2**64


@dataclass(frozen=True)
class ShedSettings:
    """When and how far a daemon sheds screens (times in s of the daemon's monotonic clock)."""

    high_s: float = 5.0  # the oldest queued block older than this, and not getting younger: overloaded
    low_s: float = 0.5  # younger than this, nothing dropped: calm
    sustain: int = 10  # overloaded seconds in a row before a cut (a burst of every hop at once is shorter)
    calm_s: float = 10.0  # calm this long before a raise
    margin: float = 0.8  # the share of the worker's measured capacity the kept screens may offer
    cut_margin: float = 0.6  # a cut's: measured under drops, when every screen has gaps and so no windows to
    # fit, the worker seems faster than it is with whole screens; a raise after calm measures whole ones
    min_cut: float = 0.1  # a cut takes at least this share of the kept screens away
    min_raise: float = 0.05  # a raise adds at least this share of them (else none)
    min_keep: float = 0.01  # never below: some screens stay monitored whatever the load
    turn_s: float = 60.0  # each shed screen is analysed this long in every turn_s / keep s (0: a fixed subset)


@dataclass(frozen=True)
class Load:
    """One tick of the worker's figures: ``dt`` s long; blocks ``offered`` by kept screens (queued or
    dropped), ``handled`` by the worker in ``busy_s`` s of work, ``dropped`` on a full queue; the
    oldest queued block's age at the end, ``backlog_s``; ``nominal``, the blocks per second the kept screens
send by their blocks' length, whatever got through (Zenoh holds back sensors a slow daemon cannot take)."""

    dt: float
    offered: int
    handled: int
    busy_s: float
    dropped: int
    backlog_s: float
    nominal: float = 0.0  # blocks/s the kept screens send at their own pace (their blocks' length)


class Shedder:
    """The keep fraction and its controller; ``update`` once a tick, ``keeps(id)`` for every block;
    ``never(id)``: a screen never shed.

    >>> s = Shedder(never=lambda sid: sid.startswith("crusher-"))
    >>> s.keep = 0.01
    >>> s.keeps("crusher-feed"), sum(s.keeps(f"s{i}") for i in range(1000)) < 30
    (True, True)
    """

    def __init__(self, settings: ShedSettings | None = None, never: Callable[[str], bool] = lambda sid: False):
        self.settings = settings or ShedSettings()
        self.never = never
        self.keep = 1.0  # the fraction of screens analysed (by priority)
        self.phase = 0.0  # the turns' phase, added to each rank (modulo 1)
        self.protected: set[str] = set()  # kept whatever their rank: an active spring fault
        self.commissioning: set[str] = set()  # kept whatever their rank: commissioning on request, until it ends
        self.capacity = self.offered = 0.0  # blocks/s the worker handled per busy second, and were offered, at the last change
        self._ranks: dict[str, float] = {}
        self._overloaded = 0  # overloaded ticks in a row
        self._quiet = 0  # ticks since the last overloaded one
        self._calm_s = 0.0
        self._backlog_s = 0.0  # at the last tick
        self._seen = Load(0.0, 0, 0, 0.0, 0, 0.0)  # summed over this run of overloaded (or calm) ticks

    def keeps(self, screen_id: str) -> bool:
        """Whether this screen's blocks are analysed now."""
        return self.keep >= 1.0 or self.priority(screen_id) < self.keep

    def priority(self, screen_id: str) -> float:
        """The screen's place in the shedding order now, in [0, 1): its :func:`rank` plus the turns' phase,
        modulo 1 (the highest leave first); -1 for a screen never shed."""
        if screen_id in self.protected or screen_id in self.commissioning:
            return -1.0
        r = self._ranks.get(screen_id)
        if r is None:
            if len(self._ranks) >= _RANKS_KEPT:
                self._ranks.clear()
            r = self._ranks[screen_id] = -1.0 if self.never(screen_id) else rank(screen_id)
        return r if r < 0.0 else (r + self.phase) % 1.0

    def turn(self, dt: float) -> None:
        """Move the turns on by ``dt`` s (while screens are shed): the phase goes round in ``turn_s / keep`` s."""
        if self.keep < 1.0 and self.settings.turn_s > 0.0:
            self.phase = (self.phase + dt * self.keep / self.settings.turn_s) % 1.0

    def update(self, load: Load) -> bool:
        """Take one tick's figures and move the turns on; True when ``keep`` changed."""
        self.turn(load.dt)
        s, before = self.settings, self.keep
        stuck = load.backlog_s > s.high_s and load.backlog_s >= self._backlog_s
        over, calm = bool(load.dropped or stuck), not load.dropped and not stuck and load.backlog_s < s.low_s
        if over and not self._overloaded or calm and self._calm_s == 0.0:  # a new run: measured alone
            self._seen = Load(0.0, 0, 0, 0.0, 0, 0.0)
        w = self._seen = Load(self._seen.dt + load.dt, self._seen.offered + load.offered,
                              self._seen.handled + load.handled, self._seen.busy_s + load.busy_s,
                              self._seen.dropped + load.dropped, load.backlog_s, load.nominal)
        self._backlog_s = load.backlog_s
        if over:
            self._overloaded, self._calm_s, self._quiet = self._overloaded + 1, 0.0, 0
            if self._overloaded >= s.sustain:
                self.keep = max(s.min_keep, min(self.keep * (1 - s.min_cut), self._affordable(w, s.cut_margin)))
        elif calm:  # calm: only this ends an overload (drops every other second are one)
            self._overloaded, self._calm_s = 0, self._calm_s + load.dt
        else:
            self._calm_s, self._quiet = 0.0, self._quiet + 1
            if self._quiet >= s.sustain:  # as long with no overloaded tick as a cut takes: that one is over
                self._overloaded = 0
        if not self._overloaded:
            if self._calm_s >= s.calm_s and self.keep < 1.0:
                target = self._affordable(w, s.margin)
                if target >= self.keep * (1 + s.min_raise):  # not for a screen or two: no creeping
                    self.keep = min(1.0, target)
                self._calm_s = 0.0
        if self.keep != before or self._calm_s == 0.0 and not self._overloaded:
            self._seen, self._overloaded = Load(0.0, 0, 0, 0.0, 0, 0.0), 0
        return self.keep != before

    def _affordable(self, w: Load, margin: float) -> float:
        """The keep fraction whose blocks take ``margin`` of what the worker handles, by ``w``'s figures."""
        if w.offered <= 0 or w.dt <= 0:  # nothing came: every screen
            return 1.0
        self.capacity = w.handled / w.busy_s if w.busy_s > 0 else float("inf")  # blocks per busy second
        self.offered = max(w.offered / w.dt, w.nominal)
        return self.keep * margin * self.capacity / self.offered
