"""A live Foxglove WebSocket server of the running monitor (``monitor run --foxglove HOST:PORT``).

The Foxglove app connects (Open connection, Foxglove WebSocket, ``ws://HOST:PORT``) and sees
the same topics, schemas and JSON messages as a recording: ``<prefix>/<id>/centroid``
(every accepted block, as it arrived; or ``/accel`` and its fusion ``/fused``),
``<prefix>/<id>/features``, ``<prefix>/<id>/alerts`` and the alerts as ``foxglove.Log`` on
``monitor/log``, each stamped with the sensor's time, and a screen's topics are advertised
when its first block arrives. So ``docs/foxglove-layout.json`` works on both.

The server is the ``foxglove-sdk``'s (:func:`foxglove.start_server`) on a
:class:`foxglove.Context` of its own, so two servers in one process (a daemon and a
test, or two tests) never share channels. Logging a message costs a queue push in
the SDK (nothing at all while no client subscribes to the channel); a slow client's
queue drops its oldest messages (``message_backlog_size``), never blocks the daemon.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import foxglove

from ..errors import MonitorError
from ..io.contract import encode_block_f32, key
from ..io.recorder import LOG_TOPIC, log_entry, ns
from ..io.schemas import BY_LEAF
from ..records import Alert, CentroidBlock, Output

__all__ = ["FoxgloveView", "BACKLOG"]

BACKLOG = 1024  # messages queued per client at most; beyond, its oldest are dropped
log = logging.getLogger("monitor.foxglove")


class FoxgloveView:
    """A :class:`~monitor.live.sinks.Sink`: the daemon's data on a Foxglove WebSocket server.

    The server listens from construction on; ``port`` 0 takes a free one (see :attr:`port`).
    A port in use or a host that cannot be bound is a :class:`~monitor.errors.MonitorError`.
    """

    def __init__(self, host: str, port: int, prefix: str, option: str = "--foxglove"):
        self.prefix = prefix
        self._context = foxglove.Context()
        self._channels: dict[str, foxglove.Channel] = {}
        try:
            self._server = foxglove.start_server(name="vibscreen-monitor", host=host, port=port,
                                                 context=self._context, message_backlog_size=BACKLOG)
        except RuntimeError as exc:  # the SDK's one error type: FoxgloveError: Failed to bind port: ...
            msg = str(exc).removeprefix("FoxgloveError: ")
            raise MonitorError(f"{option} {host}:{port}: {msg}") from None
        self.host = host
        self._channel(LOG_TOPIC, "log")
        log.info("Foxglove WebSocket server on ws://%s:%d", host, self.port)

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port)

    def _channel(self, topic: str, leaf: str) -> foxglove.Channel:
        ch = self._channels.get(topic)
        if ch is None:
            _, schema = BY_LEAF[leaf]  # its title is the schema's name, as recorded
            ch = self._channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="json",
                                                           context=self._context)
        return ch

    def _log(self, topic: str, leaf: str, time_s: float, body: Callable[[], bytes]) -> None:
        ch = self._channel(topic, leaf)
        if ch.has_sinks():  # a client subscribed: only then is the message encoded
            ch.log(body(), log_time=ns(time_s))

    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None:
        leaf = topic.rsplit("/", 1)[-1]  # centroid, or accel (then ``block`` is its fusion)
        if topic not in self._channels:  # a new screen: its topics are advertised at once
            for other in ("features", "alerts") if leaf == "centroid" else ("fused", "features", "alerts"):
                self._channel(key(self.prefix, block.screen_id, other), other)
        self._log(topic, leaf, block.t0, lambda: payload)
        if leaf != "centroid":
            self._log(key(self.prefix, block.screen_id, "fused"), "fused", block.t0, lambda: encode_block_f32(block))

    def on_outputs(self, outputs: Sequence[Output]) -> None:
        for o in outputs:
            if isinstance(o, Alert):
                self._log(key(self.prefix, o.screen_id, "alerts"), "alerts", o.time, _json(o.to_dict))
                self._log(LOG_TOPIC, "log", o.time, _json(partial(log_entry, o)))
            else:
                self._log(key(self.prefix, o.screen_id, "features"), "features", o.time, _json(o.to_dict))

    def wants_every_block(self, screen_id: str) -> bool:
        ch = self._channels.get(key(self.prefix, screen_id, "centroid"))
        return ch is not None and ch.has_sinks()  # a client subscribed to its signals

    def close(self) -> None:
        """Stop the server (clients are disconnected) and close its channels."""
        self._server.stop()
        for ch in self._channels.values():
            ch.close()
        self._channels.clear()


def _json(body: Callable[[], Any]) -> Callable[[], bytes]:
    """The message, built and encoded only when called (a client subscribed)."""
    return lambda: json.dumps(body()).encode()
