"""A daemon's share of the fleet: the ``--screens`` key expression that narrows what it serves.

``--screens`` stands for the screen id in ``<prefix>/<id>/centroid``: one Zenoh key-expression
chunk such as ``north-$*`` (every id starting ``north-``), ``*`` (every screen, the default) or
``**``. The daemon subscribes and answers queries on ``<prefix>/<screens>/...``, so Zenoh routes
to it only its own screens' keys; several daemons with disjoint expressions share a fleet.

>>> canonical_screens("north-$*"), canonical_screens("$*"), canonical_screens("**")
('north-$*', '*', '**')
>>> canonical_screens("a b")
Traceback (most recent call last):
...
monitor.errors.ConfigError: --screens 'a b': a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards *, $* or **
>>> group_of("north-$*") == group_of("north-$*") != group_of("south-$*")
True

Within one ``monitor run --workers N``, worker processes split their share by a hash of the screen
id, the same on every machine and run (:func:`worker_of`):

>>> [worker_of(f"s{i}", 2) for i in range(6)], worker_of("s1", 1), worker_tag((1, 2)), worker_tag((0, 1))
([1, 1, 0, 0, 0, 0], 0, '-w2of2', '')

Whether one screen is in an expression (``monitor run --record-raw``), asked of Zenoh:

>>> m = screen_matcher("north-$*")
>>> m("north-7"), m("south-1"), screen_matcher("**")("s1")
(True, False, True)
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable

import zenoh

from ..constants import worker_of
from ..errors import ConfigError

__all__ = ["canonical_screens", "continuous_screens", "group_of", "screen_matcher", "worker_of", "worker_tag",
           "WorkerShare", "key_screen", "ALL_SCREENS", "NO_SCREENS"]

ALL_SCREENS = "*"  # every screen: the daemon's default share
NO_SCREENS = "none"  # --record-raw none: no screen's raw blocks continuously, only around alerts
_ID_CHARS = re.compile(r"[A-Za-z0-9_-]*")


def canonical_screens(expr: str, flag: str = "--screens") -> str:
    """``expr`` in Zenoh's canonical form (``$*`` alone is ``*``); raises :class:`ConfigError`, one line
    naming ``flag``."""
    bare = expr.replace("**", "").replace("$*", "").replace("*", "")
    if not expr or "/" in expr or not _ID_CHARS.fullmatch(bare):
        raise ConfigError(f"{flag} {expr!r}: a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards "
                          "*, $* or **")
    try:
        canon = str(zenoh.KeyExpr.autocanonize(f"s/{expr}/centroid"))
    except zenoh.ZError as exc:
        why = str(exc).split(" at /", 1)[0].split(": ", 1)[-1]
        raise ConfigError(f"{flag} {expr!r}: not a Zenoh key expression ({why})") from None
    return canon[len("s/"):-len("/centroid")]


def group_of(screens: str) -> str:
    """The failover group of the daemons serving ``screens``: a key chunk (hex) that names it."""
    return hashlib.sha256(canonical_screens(screens).encode()).hexdigest()[:12]


def worker_tag(worker: tuple[int, int]) -> str:
    """What names worker (k, N)'s files and failover group: empty for a lone process."""
    k, n = worker
    return f"-w{k + 1}of{n}" if n > 1 else ""


def screen_matcher(screens: str) -> Callable[[str], bool]:
    """Whether a screen id is one of ``screens`` (a canonical expression), by Zenoh's own matching."""
    expr = zenoh.KeyExpr(f"s/{screens}/centroid")
    return lambda screen_id: expr.intersects(zenoh.KeyExpr(f"s/{screen_id}/centroid"))


def continuous_screens(label: str, flag: str = "--record-raw") -> tuple[str, Callable[[str], bool]]:
    """A ``--record-raw`` label as (its canonical form, whether a screen's raw blocks are all recorded):
    ``none`` is no screen; raises :class:`ConfigError` for a bad expression."""
    if label == NO_SCREENS:
        return NO_SCREENS, lambda screen_id: False
    screens = canonical_screens(label, flag)
    return screens, screen_matcher(screens)


class WorkerShare:
    """Whether worker ``(k, N)`` serves a key ``<prefix>/<id>/<leaf>``, remembered per key (at most
    ``CACHE`` keys: a flood of made-up keys costs recomputation, not memory)."""

    CACHE = 100_000

    def __init__(self, worker: tuple[int, int]):
        self.k, self.n = worker
        self._owned: dict[str, bool] = {}

    def __call__(self, key: str) -> bool:
        if self.n == 1:
            return True  # a lone daemon: every key, nothing to remember
        mine = self._owned.get(key)
        if mine is None:
            mine = worker_of(key_screen(key) or "", self.n) == self.k
            if len(self._owned) >= self.CACHE:
                self._owned.clear()
            self._owned[key] = mine
        return mine

    def __str__(self) -> str:
        return f"{self.k + 1}/{self.n}"


def key_screen(key: str) -> str | None:
    """The screen id of a block's key ``<prefix>/<id>/<leaf>``, unchecked (the Zenoh callback's; ingest
    checks it), or None for a key of fewer than three chunks.

    >>> key_screen("screens/north-1/centroid"), key_screen("centroid")
    ('north-1', None)
    """
    parts = key.rsplit("/", 2)
    return parts[1] if len(parts) == 3 else None
