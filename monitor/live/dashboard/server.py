"""The dashboard's HTTP server: aiohttp on an event loop of its own thread, pages, JSON and server-sent events.

Read-only (GET only). One task builds the fleet snapshot at most once per
``period_s`` while a fleet page is open, serialises it once and hands the same
bytes to every open page; a page that cannot keep up gets the newest snapshot,
never a queue of old ones. A screen page gets its screen's detail once per
``period_s`` (the trend as new points after the first message).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import socket
import threading
from collections import Counter
from collections.abc import Awaitable, Callable, Sequence
from pathlib import Path
from typing import Any

import orjson
from aiohttp import web

from ...constants import valid_screen_id
from ...errors import MonitorError
from ...records import CentroidBlock, Output
from .fleet import FleetView

__all__ = ["DashboardServer", "STATIC"]

STATIC = Path(__file__).parent / "static"
HEADERS = {"Content-Security-Policy": "default-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data:; "
                                      "frame-ancestors 'none'",
           "X-Content-Type-Options": "nosniff", "Referrer-Policy": "no-referrer", "Cache-Control": "no-store"}
Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]


@web.middleware
async def _headers(request: web.Request, handler: Handler) -> web.StreamResponse:
    resp = await handler(request)
    resp.headers.update(HEADERS)
    return resp


def _page(name: str) -> Handler:
    async def page(request: web.Request) -> web.StreamResponse:
        return web.FileResponse(STATIC / name)

    return page


class DashboardServer:
    """Serves ``view`` on ``host:port`` from now until :meth:`close`; also the daemon's Sink of it."""

    def __init__(self, view: FleetView, host: str, port: int, period_s: float = 1.0):
        self.view, self.host, self.period_s = view, host, period_s
        self._subscribers: set[asyncio.Queue[bytes]] = set()
        self._watched: Counter[str] = Counter()  # open screen pages, by screen
        self._closing = threading.Event()
        self._loop = asyncio.new_event_loop()
        self._runner = web.AppRunner(self._app(), access_log=None, shutdown_timeout=1.0)
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            self._sock = socket.create_server((host, port), family=family)
        except OSError as exc:
            raise MonitorError(f"--http {host}:{port}: cannot listen there "
                               f"({os.strerror(exc.errno) if exc.errno else exc})") from None
        self.port = int(self._sock.getsockname()[1])
        ready: concurrent.futures.Future[None] = concurrent.futures.Future()
        self._thread = threading.Thread(target=self._serve, args=(ready,), name="dashboard", daemon=True)
        self._thread.start()
        ready.result(timeout=30)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def _app(self) -> web.Application:
        app = web.Application(middlewares=[_headers])
        app.router.add_get("/", _page("index.html"))
        app.router.add_get("/screen", _page("screen.html"))
        app.router.add_get("/api/fleet", self._fleet_json)
        app.router.add_get("/api/screen/{sid}", self._screen_json)
        app.router.add_get("/events/fleet", self._fleet_events)
        app.router.add_get("/events/screen/{sid}", self._screen_events)
        app.router.add_static("/static/", STATIC)
        return app

    def _serve(self, ready: concurrent.futures.Future[None]) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._runner.setup())
            self._loop.run_until_complete(web.SockSite(self._runner, self._sock).start())
        except BaseException as exc:  # noqa: BLE001 - handed to the thread that waits for the start
            ready.set_exception(exc)
            self._loop.close()
            return
        ready.set_result(None)
        broadcast = self._loop.create_task(self._broadcast())
        self._loop.run_forever()
        broadcast.cancel()
        self._loop.run_until_complete(self._runner.cleanup())
        self._loop.close()

    # --- the Sink the daemon and replay call ------------------------------
    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        self.view.on_block(topic, block, payload)

    def on_outputs(self, outputs: Sequence[Output]) -> None:
        self.view.on_outputs(outputs)

    def wants_every_block(self, screen_id: str) -> bool:
        return self._watched[screen_id] > 0  # a screen page shows its signals

    def close(self) -> None:
        """Stop serving: open event streams end, the port is released."""
        if self._closing.is_set() or self._loop.is_closed():
            return
        self._closing.set()
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10)

    # --- handlers ----------------------------------------------------------
    @staticmethod
    def _json(doc: Any) -> web.Response:
        return web.Response(body=orjson.dumps(doc), content_type="application/json")

    async def _fleet_json(self, request: web.Request) -> web.Response:
        return self._json(self.view.fleet())

    def _sid(self, request: web.Request) -> str:
        sid = request.match_info["sid"]
        if not valid_screen_id(sid):
            raise web.HTTPNotFound(text="no such screen")
        return sid

    async def _screen_json(self, request: web.Request) -> web.Response:
        detail = self.view.detail(self._sid(request))
        if detail is None:
            raise web.HTTPNotFound(text="no such screen")
        return self._json(detail)

    async def _open_stream(self, request: web.Request) -> web.StreamResponse:
        resp = web.StreamResponse(headers={"Content-Type": "text/event-stream", **HEADERS})
        await resp.prepare(request)
        return resp

    async def _broadcast(self) -> None:
        while True:
            await asyncio.sleep(self.period_s)
            if self._subscribers:
                data = orjson.dumps(self.view.fleet())
                for q in list(self._subscribers):
                    if q.full():
                        q.get_nowait()  # drop the older snapshot: only the newest matters
                    q.put_nowait(data)

    async def _fleet_events(self, request: web.Request) -> web.StreamResponse:
        resp = await self._open_stream(request)
        q: asyncio.Queue[bytes] = asyncio.Queue(maxsize=1)
        q.put_nowait(orjson.dumps(self.view.fleet()))
        self._subscribers.add(q)
        try:
            while not self._closing.is_set():
                try:
                    data = await asyncio.wait_for(q.get(), timeout=5 * self.period_s)
                except asyncio.TimeoutError:
                    await resp.write(b": keep-alive\n\n")
                    continue
                await resp.write(b"data: " + data + b"\n\n")
        except (ConnectionResetError, ConnectionError):
            pass
        finally:
            self._subscribers.discard(q)
        return resp

    async def _screen_events(self, request: web.Request) -> web.StreamResponse:
        sid = self._sid(request)
        if self.view.detail(sid) is None:
            raise web.HTTPNotFound(text="no such screen")
        resp = await self._open_stream(request)
        since: float | None = None
        self._watched[sid] += 1
        try:
            while not self._closing.is_set():
                detail = self.view.detail(sid, since)
                if detail is None:
                    await resp.write(b"event: gone\ndata: {}\n\n")
                    break
                detail["append"] = since is not None
                if detail["trend"]:
                    since = detail["trend"][-1][0]
                await resp.write(b"data: " + orjson.dumps(detail) + b"\n\n")
                await asyncio.sleep(self.period_s)
        except (ConnectionResetError, ConnectionError):
            pass
        finally:
            self._watched[sid] -= 1
        return resp
