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
>>> canonical_screens("_monitor")
Traceback (most recent call last):
...
monitor.errors.ConfigError: --screens '_monitor': matches no screen (an id is at most 64 characters, and _monitor is the monitor's own)
>>> group_of("north-$*") == group_of("north-$*") != group_of("south-$*")
True

Within one ``monitor run --workers N``, worker processes split their share by the screen id's last
character, dealt out in turn (:func:`share_of`: the same on every machine and run; ids numbered in
sequence spread evenly). Each worker subscribes only to its own characters' keys (:func:`share_chunks`),
so Zenoh routes each block to the one worker that analyses it, and no worker receives, wakes for or
turns away another's:

>>> [share_of(f"s{i}", 2) for i in range(6)], share_of("s1", 1), worker_tag((1, 2)), worker_tag((0, 1))
([0, 1, 0, 1, 0, 1], 0, '-w2of2', '')
>>> share_chunks("north-$*", (1, 32)), share_chunks("north-$*", (31, 32))
(['north-$*1', 'north-$*x'], ['north-$*v', 'north-$*-', 'north-'])
>>> share_chunks("*", (0, 1)), share_chunks("north-7", (1, 2)), share_chunks("north-7", (0, 2))
(['*'], ['north-7'], [])

Whether one screen is in an expression (``monitor run --record-raw``), asked of Zenoh:

>>> m = screen_matcher("north-$*")
>>> m("north-7"), m("south-1"), screen_matcher("**")("s1")
(True, False, True)
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable, Sequence

import zenoh

from ..constants import MONITOR_ID
from ..errors import ConfigError

__all__ = ["canonical_screens", "continuous_screens", "group_of", "screen_matcher", "share_of", "share_chunks", "share_note",
           "once_each", "firsts",
           "worker_tag", "key_screen", "ALL_SCREENS", "NO_SCREENS"]

ALL_SCREENS = "*"  # every screen: the daemon's default share
NO_SCREENS = "none"  # --record-raw none: no screen's raw blocks continuously, only around alerts
OnSample = Callable[[zenoh.Sample], None]
_ID_CHARS = re.compile(r"[A-Za-z0-9_-]*")
# the 64 characters a screen id may end in, dealt out to the workers in turn (digits first: numbered ids)
_LAST_CHARS = "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_-"


def canonical_screens(expr: str, flag: str = "--screens") -> str:
    """``expr`` in Zenoh's canonical form (``$*`` alone is ``*``); raises :class:`ConfigError`, one line
    naming ``flag``."""
    bare = expr.replace("**", "").replace("$*", "").replace("*", "")
    if not expr or "/" in expr or not _ID_CHARS.fullmatch(bare):
        raise ConfigError(f"{flag} {expr!r}: a screen id is 1-64 of A-Z a-z 0-9 _ -, with Zenoh's wildcards "
                          "*, $* or **")
    if len(bare) > 64 or expr == MONITOR_ID:
        raise ConfigError(f"{flag} {expr!r}: matches no screen (an id is at most 64 characters, and "
                          f"{MONITOR_ID} is the monitor's own)")
    try:
        canon = str(zenoh.KeyExpr.autocanonize(f"s/{expr}/centroid"))
    except zenoh.ZError as exc:
        why = str(exc).split(" at /", 1)[0].split(": ", 1)[-1]
        raise ConfigError(f"{flag} {expr!r}: not a Zenoh key expression ({why})") from None
    return canon[len("s/"):-len("/centroid")]


def group_of(screens: str) -> str:
    """The failover group of the daemons serving ``screens``: a key chunk (hex) that names it. ``*`` and
    ``**`` serve the same screens (an id is one chunk), so they are one group.

    >>> group_of("**") == group_of("*") == group_of("$*")
    True
    """
    canon = canonical_screens(screens)
    return hashlib.sha256((ALL_SCREENS if canon == "**" else canon).encode()).hexdigest()[:12]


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


def share_of(screen_id: str, workers: int) -> int:
    """Which of ``workers`` processes (0-based) of one ``monitor run --workers N`` serves ``screen_id``
    (a valid id): the place of its last character in the dealing order, modulo ``workers``."""
    return _LAST_CHARS.index(screen_id[-1]) % workers if workers > 1 else 0


def share_note(worker: tuple[int, int]) -> str:
    """What a worker's log says of its share: empty for a lone process.

    >>> share_note((1, 16))
    ' (worker 2 of 16: the ids ending in 1 h x N)'
    """
    k, n = worker
    return f" (worker {k + 1} of {n}: the ids ending in {' '.join(_LAST_CHARS[k::n])})" if n > 1 else ""


def share_chunks(screens: str, worker: tuple[int, int]) -> list[str]:
    """The key chunks worker ``(k, N)`` subscribes to for its part of ``screens`` (canonical): ``screens``
    narrowed to the ids ending in each of its characters (none, if every id of ``screens`` ends in
    another worker's character)."""
    k, n = worker
    if n == 1:
        return [screens]
    if screens in ("*", "**"):
        return [f"$*{c}" for c in _LAST_CHARS[k::n]]
    if not screens.endswith("$*"):  # a literal last character: every id of the expression ends in it
        return [screens] if share_of(screens, n) == k else []
    stem = screens[:-2]  # ``stem$*`` is ``stem`` followed by one more character or by none
    return [f"{stem}$*{c}" for c in _LAST_CHARS[k::n]] + share_chunks(stem, worker)


def once_each(chunks: Sequence[str], on_sample: OnSample) -> list[tuple[str, OnSample]]:
    """Each of a worker's ``chunks`` with its subscriber's callback: ``on_sample``, but for a chunk that
    overlaps an earlier one, only for the blocks of the screens :func:`firsts` gives it (Zenoh gives a
    block to every subscriber whose key expression matches, so each block reaches the worker once)."""
    def only(keeps: Callable[[str], bool]) -> OnSample:
        return lambda s: on_sample(s) if keeps(key_screen(str(s.key_expr)) or "") else None
    return [(c, on_sample if keeps is None else only(keeps)) for c, keeps in zip(chunks, firsts(chunks))]


def firsts(chunks: Sequence[str]) -> list[Callable[[str], bool] | None]:
    """For each of ``chunks``, None if it overlaps no earlier one, else whether a screen id is in none of the
    earlier ones it overlaps. ``a$*b$*``'s worker of ``b`` subscribes to ``a$*b$*b`` and to ``a$*b``, which
    ``abb`` both matches:

    >>> first, second = firsts(["a$*b$*b", "a$*b"])
    >>> first, second("abb"), second("ab"), firsts(share_chunks("north-$*", (31, 32)))
    (None, False, True, [None, None, None])
    """
    def none_of(earlier: list[Callable[[str], bool]]) -> Callable[[str], bool]:
        return lambda sid: not any(m(sid) for m in earlier)
    overlaps = [[screen_matcher(d) for d in chunks[:i] if _chunk(d).intersects(_chunk(c))] for i, c in enumerate(chunks)]
    return [none_of(e) if e else None for e in overlaps]


def _chunk(screens: str) -> zenoh.KeyExpr:
    return zenoh.KeyExpr(f"s/{screens}/centroid")


def key_screen(key: str) -> str | None:
    """The screen id of a block's key ``<prefix>/<id>/<leaf>``, unchecked (the Zenoh callback's; ingest
    checks it), or None for a key of fewer than three chunks.

    >>> key_screen("screens/north-1/centroid"), key_screen("centroid")
    ('north-1', None)
    """
    parts = key.rsplit("/", 2)
    return parts[1] if len(parts) == 3 else None
