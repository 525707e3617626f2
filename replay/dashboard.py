"""``python -m replay FILE.mcap --http HOST:PORT``: the daemon's web dashboard, for a recording.

The pages fill while the recording replays and stay up after it, until Ctrl-C.
:func:`fan_out` lets the dashboard and ``--plot``'s capture hear the same
replay (the engine takes one ``on_block`` and one ``on_outputs``).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

from monitor.records import CentroidBlock, Output

if TYPE_CHECKING:
    from monitor.io.replay import OnBlock, OnOutputs
    from monitor.live.dashboard import DashboardServer

__all__ = ["fan_out", "serve_until_interrupted"]

class _Hears(Protocol):
    def on_block(self, topic: str, block: CentroidBlock, payload: bytes) -> None: ...
    def on_outputs(self, outputs: list[Output]) -> None: ...


def fan_out(sinks: Sequence[_Hears]) -> tuple[OnBlock | None, OnOutputs | None]:
    """One ``on_block`` and one ``on_outputs`` calling every sink in turn (None, None: no sink)."""
    if not sinks:
        return None, None

    def on_block(topic: str, block: CentroidBlock, payload: bytes) -> None:
        for s in sinks:
            s.on_block(topic, block, payload)

    def on_outputs(outputs: list[Output]) -> None:
        for s in sinks:
            s.on_outputs(outputs)

    return on_block, on_outputs


def serve_until_interrupted(server: DashboardServer, stop: threading.Event | None = None) -> None:
    """Keep serving after the replay until Ctrl-C (or ``stop``), then close the server."""
    print(f"dashboard: the replay stays on {server.url} until Ctrl-C", file=sys.stderr, flush=True)
    stop = stop or threading.Event()
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        print("dashboard stopped", file=sys.stderr, flush=True)
    finally:
        server.close()
