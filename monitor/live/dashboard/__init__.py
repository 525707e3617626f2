"""The operator's web dashboard (``monitor run --http``, ``replay --http``): fleet and screen pages, live.

:class:`FleetView` keeps what the pages show from the daemon's blocks and
outputs; :class:`DashboardServer` serves it (aiohttp, server-sent events) and is
the daemon's :class:`~monitor.live.sinks.Sink` of it. The pages, their
stylesheet and uPlot (MIT, in ``static/uplot/``) ship inside the package.
"""

from __future__ import annotations

from ...pipeline.config import MonitorConfig
from .fleet import FleetView
from .server import DashboardServer

__all__ = ["FleetView", "DashboardServer", "start_dashboard"]


def start_dashboard(address: tuple[str, int], config: MonitorConfig | None = None, live: bool = True,
                    period_s: float = 1.0, forget_after_s: float = 3600.0) -> DashboardServer:
    """Listen on ``address`` (host, port) now (a port in use is a one-line MonitorError) and serve a
    fresh :class:`FleetView` of ``config``'s screens (live: a screen silent for ``forget_after_s`` is
    dropped, as the daemon evicts it); feed it as a Sink, close it when done."""
    view = FleetView(config, live=live, forget_after_s=forget_after_s)
    return DashboardServer(view, address[0], address[1], period_s)
