"""Active/standby daemons on one share of the fleet, elected with Zenoh liveliness.

Every daemon of a failover group (the same ``--prefix``, ``--screens`` and, with ``--workers N``, the
same worker k of N) asks Zenoh every
``POLL_S`` which liveliness tokens ``<prefix>/_monitor/active/<group>/*`` exist (a snapshot, kept
by Zenoh itself: a token lives as long as its session). It starts as standby, and declares its own
token ``<group>/<UNIX ns>-<zid>-<claim>`` (becoming active) only once its snapshots show the group empty:
two in a row for a daemon that has seen another's token vanish, enough to span ``SETTLE_S`` for a
newcomer that never saw one (its view of the group is the least proven). Only a snapshot that
answered counts: one that timed out or failed (a router too slow on a loaded machine) shows nothing
either way.
Zenoh drops a token when its session closes or its link's lease runs out (a killed process: at
once; a lost host: within the lease, see :func:`monitor.live.transport.set_lease`); the standby
then sees none and takes over. A daemon that starts (or returns) while another is active stays
standby: no automatic hand back, so never two daemons alerting after a restart.

Should two be active at once, their tokens' :func:`standing` decides which stays. A ``takeover`` (a
claim made after seeing another token, or late after start) outranks a ``fresh`` one (a newcomer's,
within ``FRESH_S`` of its start, having never seen a token), the later takeover the other (it served
while the other was cut off or stalled beyond its lease) and the older fresh claim the other: a
newcomer whose first snapshots missed an established daemon yields to it, which is warm and has its
alerts raised, rather than taking over with no window of data.

Snapshots rather than a liveliness subscriber: a subscriber's history arrives some time after its
declaration, and a query made meanwhile may find no token although one exists.
"""

from __future__ import annotations

import logging
import math
import threading
import time

import zenoh

from .subset import group_of

__all__ = ["Failover", "POLL_S", "QUERY_TIMEOUT_S", "standing"]

POLL_S = 0.25  # s between liveliness snapshots
QUERY_TIMEOUT_S = 3.0  # one snapshot waits at most this long for the router
SETTLE_S = 1.0  # a newcomer's empty snapshots span this before it claims
FRESH_S = 10.0  # a claim this soon after start, with no token ever seen, is a newcomer's (fresh)
FRESH, TAKEOVER = "fresh", "takeover"
log = logging.getLogger("monitor.daemon")


def standing(key: str) -> tuple[int, int, str]:
    """A token's rank when two daemons of a group are active at once: the higher stays. Any takeover
    ranks above any fresh claim; of two takeovers the later, of two fresh claims the older (a key of another
    form ranks as a takeover, by the UNIX ns it starts with); the name breaks ties.

    >>> old, new = "g/00000000000000000001-a-fresh", "g/00000000000000000002-b-fresh"
    >>> max([old, new], key=standing) == old  # a newcomer that missed the active one yields to it
    True
    >>> took = "g/00000000000000000003-b-takeover"  # took over while the old one was cut off
    >>> later = "g/00000000000000000004-c-takeover"
    >>> max([old, took, later], key=standing) == later
    True
    """
    name, ns = _name(key), _ns(key)
    return (0, -ns, name) if name.endswith(f"-{FRESH}") else (1, ns, name)


class Failover:
    """Whether this daemon is the active one of its group (:attr:`active`), kept up to date."""

    def __init__(self, session: zenoh.Session, prefix: str, screens: str, worker: str = ""):
        self.session = session
        self.group = group_of(screens) + worker  # worker k of --workers N pairs with the other side's k
        self.base = f"{prefix}/_monitor/active/{self.group}"
        self.active = False
        self.resolved = False  # a snapshot has answered
        self._zid = str(session.info.zid())
        self._started = time.monotonic()
        self._seen = False  # another daemon's token has been seen (so a claim is a takeover)
        self._mine: str | None = None
        self._token: zenoh.LivelinessToken | None = None
        self._empty = 0  # answered snapshots in a row without another daemon's token
        self._failing = False  # the last snapshot did not answer (logged once per run of them)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="monitor-failover", daemon=True)
        self._thread.start()
        log.info("failover group %s (%s/%s): standby until the others are known", self.group, prefix, screens)

    def _others(self) -> list[str] | None:
        """The other daemons' tokens of the group alive now, or None when the snapshot did not answer (an
        error reply: Zenoh's timeout; or the query failed), which says nothing about the group."""
        try:
            replies = list(self.session.liveliness().get(f"{self.base}/*", timeout=QUERY_TIMEOUT_S))
        except zenoh.ZError as exc:
            self._failed(str(exc))
            return None
        errors = [r.err.payload.to_string() for r in replies if r.err is not None]
        if errors:
            self._failed(errors[0])
            return None
        self._failing = False
        return [k for r in replies if r.ok is not None and (k := str(r.ok.key_expr)) != self._mine]

    def _failed(self, why: str) -> None:
        if not self._failing:
            log.warning("failover group %s: a liveliness snapshot did not answer (%s); not counted", self.group, why)
        self._failing = True

    def _run(self) -> None:
        while not self._stop.is_set():
            others = self._others()
            if others is None:
                self._empty = 0  # "two in a row" means two that answered
            else:
                if not self.resolved and others:
                    log.warning("failover group %s: standby (%s is active)", self.group, _name(max(others, key=standing)))
                self.resolved = True
                self._decide(others)
            self._stop.wait(POLL_S)

    def _decide(self, others: list[str]) -> None:
        self._seen = self._seen or bool(others)
        self._empty = 0 if others else self._empty + 1
        needed = 2 if self._seen else 1 + math.ceil(SETTLE_S / POLL_S)  # two: not one that came too soon
        if self._token is None and self._empty >= needed:
            self._claim()
        elif self._token is not None and self._mine is not None and others:
            lead = max(others, key=standing)
            if standing(lead) > standing(self._mine):
                later = _ns(lead) > _ns(self._mine)
                self._token.undeclare()
                self._token, self._mine = None, None
                self._switch(False, f"{_name(lead)} {'became active later' if later else 'was active before this claim'}")

    def _claim(self) -> None:
        fresh = not self._seen and time.monotonic() - self._started < FRESH_S
        self._mine = f"{self.base}/{time.time_ns():020d}-{self._zid}-{FRESH if fresh else TAKEOVER}"
        self._token = self.session.liveliness().declare_token(self._mine)
        self._switch(True, "no other daemon of the group is active" + ("; a newcomer's claim" if fresh else ""))

    def _switch(self, active: bool, why: str) -> None:
        self.active = active
        log.warning("failover group %s: %s (%s)", self.group, "ACTIVE" if active else "standby", why)

    def close(self) -> None:
        """Stop deciding and give the token up (a standby takes over within ``2 * POLL_S``)."""
        self._stop.set()
        self._thread.join(timeout=QUERY_TIMEOUT_S + 2.0)
        self.active = False
        if self._token is not None:
            self._token.undeclare()
            self._token = None


def _name(key: str) -> str:
    """A token's last chunk (``<UNIX ns>-<zid>-<claim>``), as the log names a daemon."""
    return key.rsplit("/", 1)[-1]


def _ns(key: str) -> int:
    """When a token was declared (UNIX ns; 0 for a key of another form)."""
    head = _name(key).partition("-")[0]
    return int(head) if head.isdigit() else 0
