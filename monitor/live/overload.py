"""The daemon's side of load shedding (:mod:`.shedding`): the door the subscriber callback asks, the
worker's figures, and the alerts and status replies that say which screens are not monitored.

A shed screen raises ``not_monitored`` (level warning, on ``<prefix>/<id>/alerts``), cleared when its
blocks are analysed again; in turns (``ShedSettings.turn_s``), once in an overload, cleared when it ends or
the screen is never shed again (a spring fault found in a turn); while any screen is shed the monitor raises ``overload`` (alarm, on
``<prefix>/_monitor/alerts``), raised again with the new counts whenever the kept fraction changes.
A screen with an active spring fault is never shed, nor one commissioning on an operator's request
(:meth:`Overload.commissioning`) until the pipeline says its commissioning ended (learned, refused, or the
screen forgotten; asked once a tick). The first commissioning of ``baseline = "learn"`` is not protected:
a fleet just started would be all of it, and none could be shed. A shed screen's status reply says ``"shed": true``
(one is given even for a screen none of whose blocks was ever analysed); it is never ``sensor_stale``
and never forgotten while its blocks come, and the gap when it comes back restarts its analysis as any
gap does. So does a gap the queue made by dropping blocks (:meth:`Overload.lost`): neither is the
sensor's silence. Alert times are the wall clock's, as the monitor's other own alerts.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Any

from ..constants import AlertKind, Level, valid_screen_id
from ..pipeline.core import MAX_SCREENS
from ..records import Alert, Output
from .shedding import Load, Shedder, ShedSettings
from .ingest import Item
from .subset import NO_SCREENS, continuous_screens, key_screen
from .supervise import MONITOR_ID

__all__ = ["Overload", "shed_status"]

_KEYS_KEPT = 4 * MAX_SCREENS  # keys with a loss pending, and excused items, kept in mind at most


class Overload:
    """What the daemon sheds, and why (``settings`` None: nothing is ever shed; ``never``: the screens never
    shed, a key expression for the screen id or ``none``; raises :class:`~monitor.errors.ConfigError`)."""

    def __init__(self, settings: ShedSettings | None, evict_after_s: float, stale_after_s: float,
                 never: str = NO_SCREENS, commissions: Callable[[str], bool] = lambda sid: False):
        self.never, never_shed = continuous_screens(never, "--never-shed")
        self.shedder = Shedder(settings, never_shed) if settings is not None else None
        self.commissions = commissions  # whether a screen's commissioning is still under way (the pipeline's)
        self.evict_after_s, self.stale_after_s = evict_after_s, stale_after_s
        self.arrived: dict[str, float] = {}  # screens shed: their last block's arrival (monotonic s)
        self.blocks_shed = 0
        self.alerted: set[str] = set()  # screens whose not_monitored alert is raised
        self._pending: dict[str, float] = {}  # keys that lost a block since their last queued one: when (oldest first)
        self._excused: dict[tuple[str, float], None] = {}  # (key, arrival) of the first queued after a loss
        self._shed_queued: dict[str, float] = {}  # keys the worker shed queued blocks of: the last one's arrival
        self._offered = self._handled = self._dropped = 0
        self._busy_s, self._last, self._keep_shown = 0.0, time.monotonic(), 1.0
        self._pace: dict[str, float] = {}  # screen: blocks per second at its own pace

    def admits(self, key: str) -> bool:
        """Whether a block on ``key`` (``<prefix>/<id>/<leaf>``) goes to the queue; the subscriber callback's."""
        if self._keeps(key):
            self._offered += 1
            return True
        self._turn_away(key)
        return False

    def priority(self, key: str) -> float:
        """The shedding order of the block's screen (the queue refuses the highest first when nearly full:
        :meth:`~monitor.live.ingest.ByteQueue.put_ranked`); 0 when shedding is off (every screen alike)."""
        sid = key_screen(key) if self.shedder is not None else None
        return 0.0 if sid is None or self.shedder is None else self.shedder.priority(sid)

    def still_kept(self, items: Sequence[Item]) -> Sequence[Item]:
        """The queued ``items`` (key, payload, arrival, encoding) whose screens are still kept: a cut sheds
        what is queued too, so the backlog of the screens it turns away is not worked off before the
        rest (that backlog would look like an overload that lasts); the worker's, before analysing."""
        if self.shedder is None or self.shedder.keep >= 1.0:
            return items
        kept = []
        for item in items:
            if self._keeps(item[0]):
                kept.append(item)
            else:
                self._turn_away(item[0], item[2])
        return kept

    def _keeps(self, key: str) -> bool:
        sh = self.shedder
        sid = key_screen(key) if sh is not None and sh.keep < 1.0 else None
        return sid is None or sh is None or sh.keeps(sid)

    def _turn_away(self, key: str, arrival: float | None = None) -> None:
        """A block on ``key`` is shed (``arrival``: a queued one's, which :meth:`queued` was told of)."""
        self.blocks_shed += 1
        self.lost(key, arrival)
        if arrival is not None:  # the worker's: the key's next blocks may be queued already, without an excuse
            self._shed_queued.pop(key, None)
            _remember(self._shed_queued, key, arrival)
        sid = key_screen(key) or ""
        if sid in self.arrived or len(self.arrived) < MAX_SCREENS and valid_screen_id(sid) and sid != MONITOR_ID:
            self.arrived[sid] = time.monotonic()

    def lost(self, key: str, arrival: float | None = None) -> None:
        """A block on ``key`` was dropped (the queue was full) or shed (``arrival``: that of a block
        :meth:`queued` was told of)."""
        if arrival is not None:
            self._excused.pop((key, arrival), None)  # it never reached the queue: its excuse goes to the next
        self._pending.pop(key, None)  # to the end: the order is the last loss's
        _remember(self._pending, key, time.monotonic())

    def queued(self, key: str, arrival: float) -> None:
        """A block on ``key`` that arrived at ``arrival`` is being queued (called before: the worker may take
        it at once): the first after a loss is excused, unless it came ``stale_after_s`` after the loss (a
        silence that long, after it, is the sensor's)."""
        if self._pending and arrival - self._pending.pop(key, -float("inf")) < self.stale_after_s:
            _remember(self._excused, (key, arrival), None)

    def excused(self, items: Sequence[tuple[str, bytes, float, str]]) -> set[int]:
        """Indexes of the queued ``items`` (key, payload, arrival, encoding) that are the first after a
        loss on their key: the gap before them is no sensor's silence (the worker's, as :meth:`still_kept`)."""
        if not self._excused and not self._shed_queued:
            return set()
        out = set()
        for i, (k, _, arrival, _) in enumerate(items):
            shed = self._shed_queued.get(k)
            if shed is not None and arrival > shed:  # the first after the key's blocks the worker shed
                del self._shed_queued[k]
            else:
                shed = None
            told = (k, arrival) in self._excused  # by queued(), the first queued after a loss
            if told or shed is not None and arrival - shed < self.stale_after_s:
                out.add(i)
                self._excused.pop((k, arrival), None)
        return out

    def noted(self, outputs: Sequence[Output]) -> None:
        """Follow the spring-fault alerts (a screen with one active is never shed)."""
        if self.shedder is None:
            return
        for o in outputs:
            if isinstance(o, Alert) and o.kind == AlertKind.SPRING_FAULT:
                (self.shedder.protected.add if o.active else self.shedder.protected.discard)(o.screen_id)

    def commissioning(self, screen_id: str) -> None:
        """An operator restarted ``screen_id``'s commissioning: keep it whatever the load until it ends."""
        if self.shedder is not None and len(self.shedder.commissioning) < MAX_SCREENS:
            self.shedder.commissioning.add(screen_id)

    def worked(self, blocks: int, seconds: float, paces: Mapping[str, float]) -> None:
        """The worker handled ``blocks`` in ``seconds`` of work; ``paces``: blocks per second (1 / a block's
        length) of the screens whose blocks it accepted."""
        self._handled += blocks
        self._busy_s += seconds
        if len(self._pace) < MAX_SCREENS:
            self._pace.update(paces)

    def is_shed(self, screen_id: str) -> bool:
        return self.shedder is not None and not self.shedder.keeps(screen_id)

    def tick(self, now: float, backlog_s: float, dropped: int, known: Collection[str],
             last_arrival: dict[str, float]) -> list[Alert]:
        """Once a second, in the worker: update the shedder from the figures since the last tick
        (``dropped``: the queue's drops so far; ``known``: the pipeline's screens); the alerts that change.
        A screen taken back gets its last shed block's arrival in ``last_arrival`` (the daemon's, by which
        it judges silence), if it is there: its blocks came all along."""
        dt, self._last = now - self._last, now
        if self.shedder is None:
            return []
        pace = sum(p for sid, p in list(self._pace.items()) if self.shedder.keeps(sid))
        self.shedder.update(Load(dt, self._offered, self._handled, self._busy_s, dropped - self._dropped, backlog_s,
                                 pace))
        self._offered = self._handled = 0
        self._busy_s, self._dropped = 0.0, dropped
        self.shedder.commissioning -= {sid for sid in list(self.shedder.commissioning) if not self.commissions(sid)}
        for sid, t in list(self.arrived.items()):
            if now - t >= self.evict_after_s:
                self.arrived.pop(sid, None)
            elif not self.is_shed(sid):
                self.arrived.pop(sid, None)
                if sid in last_arrival:
                    last_arrival[sid] = max(last_arrival[sid], t)
        for sid in [sid for sid in self._pace if sid not in known and sid not in self.arrived]:
            del self._pace[sid]  # forgotten
        if self.shedder.keep >= 1.0 and not self.alerted and self._keep_shown >= 1.0:
            return []  # nothing raised, nothing to clear
        return self._alerts(self.shedder, known)

    def _alerts(self, sh: Shedder, known: Collection[str]) -> list[Alert]:
        shed = now = {sid for sid in known if self.is_shed(sid)} | set(self.arrived)
        wall, keep, turn_s = time.time(), sh.keep, sh.settings.turn_s
        if keep < 1.0 and turn_s > 0.0:  # in turns: raised once in an overload, not at every turn
            shed = now | {sid for sid in self.alerted if sh.priority(sid) >= 0.0}
        why = (f"analysed in turns, {turn_s:.0f} s in every {turn_s / keep:.0f} s: the monitor is overloaded and "
               f"analyses {keep:.0%} of its screens at a time" if turn_s > 0.0 else
               f"not analysed: the monitor is overloaded and analyses {keep:.0%} of its screens; this screen's blocks "
               "are turned away until it can take them again")
        out = [Alert(sid, wall, AlertKind.NOT_MONITORED, Level.WARNING, True, None, None, None, why)
               for sid in sorted(shed - self.alerted)]
        out += [Alert(sid, wall, AlertKind.NOT_MONITORED, Level.WARNING, False, None, None, None,
                      "analysed again: the overload has eased") for sid in sorted(self.alerted - shed)]
        self.alerted = shed
        if keep != self._keep_shown:
            self._keep_shown = keep
            n = len(set(known) | shed)
            out.append(Alert(MONITOR_ID, wall, AlertKind.OVERLOAD, Level.ALARM, keep < 1.0, None, None, None,
                             f"overloaded: {len(now)} of {n} screens not analysed now{' (they take turns)' if turn_s else ''} "
                             f"(keeping {keep:.0%}: the "
                             f"worker handled {sh.capacity:.0f} blocks per busy s, {sh.offered:.0f}/s "
                             f"came); {self.blocks_shed} blocks shed so far" if keep < 1.0 else
                             f"no longer overloaded: every screen analysed again ({self.blocks_shed} blocks shed)"))
        return out

    def reply(self) -> dict[str, Any] | None:
        """The status reply's ``monitor.shedding`` (null when shedding is off)."""
        if self.shedder is None:
            return None
        return {"keep": round(self.shedder.keep, 4), "screens_shed": len(self.alerted), "blocks_shed": self.blocks_shed,
                "never_shed": self.never, "turn_s": self.shedder.settings.turn_s,
                "commissioning": sorted(self.shedder.commissioning)}


def _remember(d: dict[Any, Any], k: Any, v: Any) -> None:
    """Add ``k`` to ``d``, forgetting the oldest entry when it holds ``_KEYS_KEPT`` (ids that never came
    back, excuses never asked for: refusing the new ones instead would leave every later loss a false
    sensor_stale). Called from several Zenoh callback threads at once."""
    if len(d) >= _KEYS_KEPT:
        with contextlib.suppress(StopIteration, KeyError, RuntimeError):  # another thread took it first
            d.pop(next(iter(d)))
    d[k] = v


def shed_status(screen_id: str) -> dict[str, Any]:
    """The status reply of a shed screen none of whose blocks was analysed (the pipeline has no state of it)."""
    return {"screen_id": screen_id, "summary": None, "latest": None, "active_alerts": [], "blocks": 0, "samples": 0,
            "gaps": 0, "rejected": {}, "stale": False, "baseline": None, "learning_baseline": False,
            "sensitivity_tolerance": None}
