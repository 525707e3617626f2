"""Layer 6, live over Zenoh: session configuration, paced publishing, the monitor daemon."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"Monitor": ".daemon", "DaemonOptions": ".daemon", "Counters": ".daemon", "PacedPublisher": ".publisher",
          "stream": ".publisher", "zenoh_config": ".transport", "free_port": ".transport", "loopback": ".transport"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
