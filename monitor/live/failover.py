"""Active/standby daemons on one share of the fleet, elected with Zenoh liveliness.

Every daemon of a failover group (the same ``--prefix``, ``--screens`` and, with ``--workers N``, the
same worker k of N) asks Zenoh every
``POLL_S`` which liveliness tokens ``<prefix>/_monitor/active/<group>/*`` exist (a snapshot, kept
by Zenoh itself: a token lives as long as its session). It starts as standby, and declares its own
token ``<group>/<UNIX ns>-<zid>`` (becoming active) only after two snapshots in a row hold none.
Zenoh drops a token when its session closes or its link's lease runs out (a killed process: at
once; a lost host: within the lease, see :func:`monitor.live.transport.set_lease`); the standby
then sees none and takes over. A daemon that starts (or returns) while another is active stays
standby: no automatic hand back, so never two daemons alerting after a restart. Should two be
active at once (they started together, or one cut off or stalled beyond its lease comes back),
the token with the larger key, the later activation, stays active (it served while the other was
silent) and the other steps down.

Snapshots rather than a liveliness subscriber: a subscriber's history arrives some time after its
declaration, and a query made meanwhile may find no token although one exists.
"""

from __future__ import annotations

import logging
import threading
import time

import zenoh

from .subset import group_of

__all__ = ["Failover", "POLL_S", "QUERY_TIMEOUT_S"]

POLL_S = 0.25  # s between liveliness snapshots
QUERY_TIMEOUT_S = 3.0  # one snapshot waits at most this long for the router
log = logging.getLogger("monitor.daemon")


class Failover:
    """Whether this daemon is the active one of its group (:attr:`active`), kept up to date."""

    def __init__(self, session: zenoh.Session, prefix: str, screens: str, worker: str = ""):
        self.session = session
        self.group = group_of(screens) + worker  # worker k of --workers N pairs with the other side's k
        self.base = f"{prefix}/_monitor/active/{self.group}"
        self.active = False
        self.resolved = False  # the first snapshot has answered
        self._zid = str(session.info.zid())
        self._mine: str | None = None
        self._token: zenoh.LivelinessToken | None = None
        self._empty = 0  # snapshots in a row without another daemon's token
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="monitor-failover", daemon=True)
        self._thread.start()
        log.info("failover group %s (%s/%s): standby until the others are known", self.group, prefix, screens)

    def _others(self) -> list[str]:
        """The other daemons' tokens of the group, alive now, sorted (the last: the latest activation)."""
        replies = self.session.liveliness().get(f"{self.base}/*", timeout=QUERY_TIMEOUT_S)
        return sorted(k for r in replies if r.ok is not None and (k := str(r.ok.key_expr)) != self._mine)

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                others = self._others()
            except zenoh.ZError as exc:
                log.error("failover: the liveliness query failed (%s)", exc)
                others = None
            if others is not None:
                if not self.resolved and others:
                    log.warning("failover group %s: standby (%s is active)", self.group, others[-1].rsplit("/", 1)[-1])
                self.resolved = True
                self._decide(others)
            self._stop.wait(POLL_S)

    def _decide(self, others: list[str]) -> None:
        self._empty = 0 if others else self._empty + 1
        if self._token is None and self._empty >= 2:  # two snapshots: not one that came too soon
            self._mine = f"{self.base}/{time.time_ns():020d}-{self._zid}"
            self._token = self.session.liveliness().declare_token(self._mine)
            self._switch(True, "no other daemon of the group is active")
        elif self._token is not None and self._mine is not None and others and others[-1] > self._mine:
            self._token.undeclare()
            self._token, self._mine = None, None
            self._switch(False, f"{others[-1].rsplit('/', 1)[-1]} became active later")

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
