"""``monitor run --workers N``: one share of the fleet analysed by N processes behind one Zenoh router.

Python runs one analysis at a time per process, so a daemon uses one core; N worker processes use N.
The parent (:func:`serve_workers`) opens a Zenoh session in router mode on the command's own endpoints
and adds a Unix socket in a private folder (mode 0700); it starts N worker processes
(``multiprocessing``, spawn), each a whole daemon (:class:`~monitor.live.daemon.Monitor`: its own queue,
worker thread, recording files ``…-wKofN.mcap``, failover group), a Zenoh client on that socket,
serving the screens :func:`~monitor.live.subset.share_of` gives it (by the id's last character) and
subscribed to those alone (:func:`~monitor.live.subset.share_chunks`), so Zenoh routes each block to
one worker only. A status query reaches
every worker and each answers for its screens, so ``<prefix>/*/status`` still gets one reply a screen.

A worker that dies is started again (logged; its screens restart their filters from the next block).
Stopping the parent (SIGINT, SIGTERM, ``--duration``) stops the workers, each draining its queue and
finishing its file as a lone daemon does, then closes the views and the router. The views
(``--http``, ``--foxglove``, ``--opcua``) run here, fed over Zenoh (:mod:`.view_feed`).
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

import zenoh

from .sinks import Sink
from .transport import SOCKET_FOLDER_PREFIX, endpoint_list, endpoints, open_session
from .view_feed import ViewFeed

__all__ = ["serve_workers", "remove_socket_folder", "WorkerTarget"]

READY_TIMEOUT_S = 60.0  # a worker that has not started monitoring by then is reported
STOP_TIMEOUT_S = 10.0  # a worker still running this long after SIGTERM is killed
RESTART_AFTER_S = (1.0, 60.0)  # a dead worker is started again after 1 s, doubling while it dies young
YOUNG_S = 30.0  # a worker that dies younger than this has its next restart put off twice as long

log = logging.getLogger("monitor.workers")

# target(k, n, endpoint, ready, *args): runs worker k of n on a client session of endpoint until SIGTERM,
# setting ``ready`` once it monitors; must be importable (spawn)
WorkerTarget = Callable[..., None]


def router_config(conf: zenoh.Config, socket_endpoint: str) -> zenoh.Config:
    """``conf`` as the workers' router: mode router, also listening on ``socket_endpoint``."""
    listen = endpoint_list(conf, "listen/endpoints") or []
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", json.dumps([*listen, socket_endpoint]))
    return conf


class _Pool:
    """The N worker processes: started, watched, restarted, stopped."""

    def __init__(self, n: int, endpoint: str, target: WorkerTarget, args: tuple[Any, ...]):
        self.ctx = mp.get_context("spawn")  # a fresh interpreter: no Zenoh session inherited from the parent
        self.n, self.endpoint, self.target, self.args = n, endpoint, target, args
        self.ready = [self.ctx.Event() for _ in range(n)]
        self.started = [0.0] * n  # monotonic s
        self.procs: list[BaseProcess] = [self._start(k) for k in range(n)]
        self.restarts = 0
        self._delay = [RESTART_AFTER_S[0] / 2] * n  # the last delay before worker k's start
        self._due: dict[int, float] = {}  # dead workers: when they start again

    def _start(self, k: int) -> BaseProcess:
        p = self.ctx.Process(target=self.target, args=(k, self.n, self.endpoint, self.ready[k], *self.args),
                             name=f"monitor-worker-{k + 1}of{self.n}")
        # Ctrl-C (SIGINT to the terminal's process group) is the parent's, which stops the workers: a worker
        # is born with it blocked, so one still starting up is not interrupted with a traceback
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            p.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        self.started[k] = time.monotonic()
        return p

    def wait_ready(self, stop: threading.Event) -> bool:
        end = time.monotonic() + READY_TIMEOUT_S
        while not all(e.is_set() for e in self.ready):
            if stop.is_set() or time.monotonic() > end or any(p.exitcode is not None for p in self.procs):
                return False
            time.sleep(0.05)
        return True

    def watch(self) -> None:
        """Start again any worker that has died: after 1 s, twice as long each time it died young
        (within ``YOUNG_S`` of its start: a crash loop), at most a minute."""
        now = time.monotonic()
        for k, p in enumerate(self.procs):
            if p.exitcode is None:
                continue
            if k not in self._due:
                young = now - self.started[k] < YOUNG_S
                self._delay[k] = min(2 * self._delay[k], RESTART_AFTER_S[1]) if young else RESTART_AFTER_S[0]
                self._due[k] = now + self._delay[k]
                log.error("worker %d of %d died (exit code %s); starting it again in %.0f s (restart %d)", k + 1,
                          self.n, p.exitcode, self._delay[k], self.restarts + 1)
                self.ready[k].clear()
            elif now >= self._due[k]:
                del self._due[k]
                self.restarts += 1
                self.procs[k] = self._start(k)

    def stop(self) -> None:
        for p in self.procs:
            if p.exitcode is None:
                p.terminate()  # SIGTERM: the worker drains and finishes its recording
        end = time.monotonic() + STOP_TIMEOUT_S
        for k, p in enumerate(self.procs):
            p.join(max(0.0, end - time.monotonic()))
            if p.exitcode is None:
                log.error("worker %d of %d did not stop within %.0f s; killed", k + 1, self.n, STOP_TIMEOUT_S)
                p.kill()
                p.join()


def remove_socket_folder(endpoint: str) -> None:
    """Remove the router socket's private folder (``unixsock-stream/<folder>/router.sock``): what a
    worker does when its parent was killed (kill -9) and could not."""
    folder = Path(endpoint.split("/", 1)[1]).parent
    if folder.name.startswith(SOCKET_FOLDER_PREFIX):
        shutil.rmtree(folder, ignore_errors=True)  # every worker tries; the first one removes it


def serve_workers(conf: zenoh.Config, n: int, target: WorkerTarget, args: tuple[Any, ...],
                  stop: threading.Event, duration_s: float | None = None, prefix: str = "screens",
                  views: Sequence[Sink] = ()) -> None:
    """Run ``n`` workers (``target``) behind a router of ``conf`` until ``stop`` or ``duration_s``, the
    ``views`` fed over Zenoh (:class:`~monitor.live.view_feed.ViewFeed`, ``prefix``)."""
    with tempfile.TemporaryDirectory(prefix=SOCKET_FOLDER_PREFIX) as folder:
        Path(folder).chmod(0o700)  # only this user reaches the workers' socket
        endpoint = f"unixsock-stream/{folder}/router.sock"
        public = endpoints(conf, "listen/endpoints")
        with open_session(router_config(conf, endpoint)) as session:
            feed = ViewFeed(session, prefix, views) if views else None
            pool = _Pool(n, endpoint, target, args)
            try:
                if pool.wait_ready(stop):
                    log.info("%d workers monitoring, behind this router listening on %s, connecting to %s", n, public,
                             endpoints(conf, "connect/endpoints"))
                elif not stop.is_set():
                    log.error("not every worker started monitoring within %.0f s", READY_TIMEOUT_S)
                deadline = time.monotonic() + duration_s if duration_s else None
                while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
                    pool.watch()
                    stop.wait(0.2)
            finally:
                pool.stop()
                if feed is not None:
                    feed.close()
