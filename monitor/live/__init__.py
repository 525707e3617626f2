"""Layer 6, live over Zenoh: session configuration, paced publishing, the monitor daemon."""

from .daemon import Counters, DaemonOptions, Monitor
from .publisher import PacedPublisher, stream
from .serve import serve
from .transport import free_port, loopback, zenoh_config

__all__ = ["Monitor", "DaemonOptions", "Counters", "serve", "PacedPublisher", "stream", "zenoh_config",
           "free_port", "loopback"]
