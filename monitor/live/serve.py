"""Running the monitor daemon until it is told to stop (``python -m monitor run``)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence

import zenoh

from ..pipeline.config import MonitorConfig
from .daemon import DaemonOptions, Monitor
from .sinks import Sink
from .transport import open_session

__all__ = ["serve"]


def serve(conf: zenoh.Config, config: MonitorConfig, options: DaemonOptions, stop: threading.Event,
          duration_s: float | None = None, views: Sequence[Sink] = (),
          ready: Callable[[], object] | None = None) -> Monitor:
    """Run a monitor on a session of ``conf`` until ``stop`` is set or ``duration_s`` has passed.

    ``views``: the :class:`Sink` s it feeds; ``ready()`` is called once the monitor has subscribed.
    Returns the stopped monitor (its recording finished, its session closed, its views closed).
    """
    with open_session(conf) as session:
        mon = Monitor(session, config, options)
        mon.sinks.extend(views)
        if ready is not None:
            ready()
        deadline = time.monotonic() + duration_s if duration_s else None
        while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            stop.wait(0.2)
        mon.stop()
    return mon
