"""Active/standby daemons on one share of the fleet, elected with Zenoh liveliness.

Every daemon of a failover group (the same ``--prefix`` and ``--screens``) watches the tokens
``<prefix>/_monitor/active/<group>/*``. It starts as standby, asks Zenoh which tokens exist, and
declares its own token ``<group>/<UNIX ns>-<zid>`` (becoming active) only when none does. Zenoh
drops a token when its session closes or its link's lease runs out (a killed process: at once;
a lost host: within the lease, see :func:`monitor.live.transport.set_lease`); the standby then
sees the token go and takes over. A daemon that starts (or returns) while another is active stays
standby: no automatic hand back, so never two daemons alerting after a restart. Should two be
active at once (they started together, or one cut off or stalled beyond its lease comes back),
the token with the larger key, the later activation, stays active (it served while the other was
silent) and the other steps down.

Liveliness callbacks only note what changed; one thread of this module declares and undeclares.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import zenoh

from .subset import group_of

__all__ = ["Failover", "RESOLVE_TIMEOUT_S"]

RESOLVE_TIMEOUT_S = 3.0  # the first liveliness query waits at most this long for the router
log = logging.getLogger("monitor.daemon")


class Failover:
    """Whether this daemon is the active one of its group (:attr:`active`), kept up to date."""

    def __init__(self, session: zenoh.Session, prefix: str, screens: str,
                 on_change: Callable[[bool], None] = lambda active: None):
        self.session, self.on_change = session, on_change
        self.group = group_of(screens)
        self.base = f"{prefix}/_monitor/active/{self.group}"
        self.active = False
        self.resolved = False  # the first liveliness query has answered
        self._zid = str(session.info.zid())
        self._others: set[str] = set()  # tokens of other daemons, alive now
        self._gone: set[str] = set()  # tokens seen deleted (a stale query reply must not revive one)
        self._mine: str | None = None
        self._token: zenoh.LivelinessToken | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._sub = session.liveliness().declare_subscriber(f"{self.base}/*", self._on_token, history=True)
        self._thread = threading.Thread(target=self._run, name="monitor-failover", daemon=True)
        self._thread.start()
        log.info("failover group %s (%s/%s): standby until the others are known", self.group, prefix, screens)

    def _on_token(self, sample: zenoh.Sample) -> None:  # a Zenoh thread: note it, decide elsewhere
        k = str(sample.key_expr)
        with self._lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                self._others.discard(k)
                self._gone.add(k)
            elif k != self._mine:
                self._others.add(k)
        self._wake.set()

    def _resolve(self) -> None:
        replies = self.session.liveliness().get(f"{self.base}/*", timeout=RESOLVE_TIMEOUT_S)
        found = {str(r.ok.key_expr) for r in replies if r.ok is not None}
        with self._lock:
            self._others |= found - self._gone - {self._mine}

    def _run(self) -> None:
        try:
            self._resolve()
        except zenoh.ZError as exc:  # as if nobody answered: the subscriber still reports every token
            log.error("failover: the liveliness query failed (%s)", exc)
        self.resolved = True
        with self._lock:
            first = min(self._others, default=None)
        if first is not None:
            log.warning("failover group %s: standby (%s is active)", self.group, first.rsplit("/", 1)[-1])
        while not self._stop.is_set():
            self._decide()
            self._wake.wait(1.0)
            self._wake.clear()

    def _decide(self) -> None:
        with self._lock:
            others = sorted(self._others)
            if self._stop.is_set() or not self.resolved:
                return
            if self._token is None and not others:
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
        self.on_change(active)

    def close(self) -> None:
        """Stop deciding and give the token up (the standby takes over at once)."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=RESOLVE_TIMEOUT_S + 2.0)
        with self._lock:
            if self._token is not None:
                self._token.undeclare()
                self._token = None
            self.active = False
        self._sub.undeclare()
