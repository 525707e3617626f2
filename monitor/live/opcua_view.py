"""An OPC UA server of the running monitor for the control room (``monitor run --opcua URL``).

The ``asyncua`` server runs in a thread of its own with its own asyncio loop. The
daemon's worker only stores the latest values per screen under a lock (a dict
assignment per block or output) and queues alerts (at most :data:`MAX_EVENTS`; beyond,
the oldest are dropped and counted); every ``period_s`` (1 s) the server's loop writes
what changed, the latest value winning, so a variable is written at most once per
second per screen whatever the data rate. The address space is in
:mod:`monitor.live.opcua_space`. Without a certificate the server offers security mode
None only; with ``cert`` and ``key`` only Basic256Sha256 SignAndEncrypt (README: Security).
A failure in the server's loop is logged and counted (:attr:`OpcUaView.errors`),
never passed to the analysis.
"""

from __future__ import annotations

import asyncio
import logging
import math
import threading
from collections import deque
from collections.abc import Coroutine, Sequence
from pathlib import Path
from typing import Any, TypeVar

from asyncua import Server, ua

from ..constants import LEVELS
from ..errors import MonitorError
from ..user_files import read_user_bytes
from ..records import Alert, CentroidBlock, Output
from .opcua_space import NAMESPACE, Space, utc

__all__ = ["OpcUaView", "MAX_EVENTS", "APPLICATION_URI"]

APPLICATION_URI = "urn:vibscreen-monitor:server"  # a certificate's subjectAltName URI should be this

MAX_EVENTS = 1000  # alerts waiting for the server's loop at most
LAST_DATA_EVERY_S = 5.0  # LastDataTime is brought up to date this often (sensor time), per screen
START_TIMEOUT_S = 30.0
log = logging.getLogger("monitor.opcua")
T = TypeVar("T")


class OpcUaView:
    """A :class:`~monitor.live.sinks.Sink` serving the fleet's state over OPC UA at ``url``.

    Listening from construction on; a bad address, a port in use or unreadable
    certificate files are a :class:`~monitor.errors.MonitorError` (nothing left running).
    """

    def __init__(self, url: str, cert: Path | None = None, key: Path | None = None, period_s: float = 1.0,
                 option: str = "--opcua"):
        self.url, self.period_s, self.errors, self.dropped_events = url, period_s, 0, 0
        self._closed = False
        self._lock = threading.Lock()
        self._pending: dict[str, dict[str, Any]] = {}
        self._last_data: dict[str, float] = {}  # per screen: the LastDataTime last written (UNIX s)
        self._events: deque[Alert] = deque()
        self._active: dict[str, dict[str, str]] = {}  # screen -> alert slot -> level (worker thread only)
        pair = None if cert is None or key is None else (_read(cert, "--opcua-cert"), _read(key, "--opcua-key"))
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="opcua-server", daemon=True)
        self._thread.start()
        quiet = logging.getLogger("asyncua")
        quiet.setLevel(logging.CRITICAL + 1)  # a refused start is our one line, not asyncua's traceback
        self._server = Server()
        self._space = Space(self._server)
        try:
            self._call(self._start(pair), START_TIMEOUT_S)
        except Exception as exc:  # noqa: BLE001 - whatever asyncua raises: one line, nothing left running
            self._halt()
            raise MonitorError(f"{option} {url}: {_reason(exc)}") from None
        finally:
            quiet.setLevel(logging.ERROR)  # its INFO and WARNING lines are per request and per session
        self._flusher = asyncio.run_coroutine_threadsafe(self._flush_loop(), self._loop)
        log.info("OPC UA server on %s (namespace %s, security %s)", url, NAMESPACE,
                 "Basic256Sha256 SignAndEncrypt" if pair else "None")

    def _call(self, coro: Coroutine[Any, Any, T], timeout: float) -> T:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)

    async def _start(self, pair: tuple[bytes, bytes] | None) -> None:
        await self._server.init()
        await self._server.set_application_uri(APPLICATION_URI)
        self._server.set_endpoint(self.url)
        self._server.set_server_name("vibscreen-monitor")
        if pair is not None:
            cert, key = pair
            await self._server.load_certificate(cert, _format(cert))
            await self._server.load_private_key(key, None, _format(key))
            self._server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
        else:
            self._server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        await self._space.build()
        await self._server.start()

    # --- the daemon's worker thread: store and return --------------------------
    def _put(self, sid: str, **values: Any) -> None:
        with self._lock:
            self._pending.setdefault(sid, {}).update(values)

    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        self._put(block.screen_id, LastDataTime=block.t_end)

    def on_outputs(self, outputs: Sequence[Output]) -> None:
        for o in outputs:
            if isinstance(o, Alert):
                self._on_alert(o)
            else:
                self._put(o.screen_id, State=str(o.state), Location=o.location or "",
                          Health=float("nan") if o.health is None else o.health)

    def _on_alert(self, a: Alert) -> None:
        active = self._active.setdefault(a.screen_id, {})
        if a.active:
            active[a.slot] = str(a.level)
        else:
            active.pop(a.slot, None)
        level = max(active.values(), key=LEVELS.index, default="none")
        self._put(a.screen_id, AlertLevel=level)
        with self._lock:
            if len(self._events) >= MAX_EVENTS:
                self._events.popleft()
                self.dropped_events += 1
            self._events.append(a)

    # --- the server's loop ------------------------------------------------------
    async def _flush_loop(self) -> None:
        while True:
            await asyncio.sleep(self.period_s)
            with self._lock:
                pending, self._pending = self._pending, {}
                events = list(self._events)
                self._events.clear()
            try:
                await self._flush(pending, events)
            except Exception:  # noqa: BLE001 - the control room's view must not stop the monitor
                self.errors += 1
                if self.errors % 100 == 1:
                    log.exception("OPC UA update failed (%d so far, logged every 100th)", self.errors)

    async def _flush(self, pending: dict[str, dict[str, Any]], events: list[Alert]) -> None:
        for sid, values in pending.items():
            if "LastDataTime" in values:  # every LAST_DATA_EVERY_S: a tag per screen per second is most of the cost
                last = values.pop("LastDataTime")
                if last - self._last_data.get(sid, -math.inf) >= LAST_DATA_EVERY_S:
                    self._last_data[sid] = last
                    values["LastDataTime"] = utc(last)
            if values:
                await self._space.write(sid, values)
        for a in events:
            await self._space.alert(a)

    def wants_every_block(self, screen_id: str) -> bool:
        return False  # the last data time only

    def close(self) -> None:
        """Stop the server and its loop; the thread is joined. A second call does nothing."""
        if self._closed:
            return
        self._closed = True
        self._flusher.cancel()
        try:
            self._call(self._server.stop(), 10.0)
        except Exception:  # noqa: BLE001 - stopping anyway
            log.exception("OPC UA server did not stop cleanly")
        self._halt()

    def _halt(self) -> None:
        try:  # sessions of clients still connected, then the loop's default executor (asyncua uses it)
            self._call(_cancel_the_rest(), 10.0)
            self._call(self._loop.shutdown_default_executor(), 10.0)
        except Exception:  # noqa: BLE001 - stopping anyway
            log.exception("OPC UA server's executor did not stop cleanly")
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10.0)
        if not self._thread.is_alive():
            self._loop.close()


async def _cancel_the_rest() -> None:
    """Cancel every task of the loop but this one, and wait for them to end."""
    tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
    for t in tasks:
        t.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)


def _read(path: Path, option: str) -> bytes:
    return read_user_bytes(path, f"{option} {path}")


def _format(content: bytes) -> str:
    """PEM or DER, by the content (asyncua would go by the file name)."""
    return "pem" if content.lstrip().startswith(b"-----BEGIN") else "der"


def _reason(exc: BaseException) -> str:
    """asyncua's or the OS's reason on one line."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror.lower()
    if isinstance(exc, TimeoutError):
        return f"the server did not start within {START_TIMEOUT_S:g} s"
    return " ".join(str(exc).split()) or type(exc).__name__

