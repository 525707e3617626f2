"""The daemon's Zenoh publishers: one per output key, declared on first use, undeclared with their screen.

A screen forgotten after ``--evict-after`` takes its ``features`` and ``alerts``
publishers with it, so a churn of screen ids (a flood of new ids, hour after
hour) leaves no declared publisher behind.
"""

from __future__ import annotations

import zenoh

__all__ = ["Outlets"]

OUTPUT_LEAVES = ("features", "alerts")  # <prefix>/<id>/<leaf>: what the monitor publishes per screen
JSON = zenoh.Encoding.APPLICATION_JSON


class Outlets:
    """Publishers of ``session`` by key; :meth:`put` declares one on first use."""

    def __init__(self, session: zenoh.Session):
        self.session = session
        self._pubs: dict[str, zenoh.Publisher] = {}

    def __len__(self) -> int:
        """How many publishers are declared."""
        return len(self._pubs)

    def put(self, topic: str, body: bytes) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            pub = self._pubs[topic] = self.session.declare_publisher(topic, encoding=JSON)
        pub.put(body)

    def drop(self, prefix: str, screen_id: str) -> None:
        """Undeclare the publishers of one screen (forgotten)."""
        for leaf in OUTPUT_LEAVES:
            pub = self._pubs.pop(f"{prefix}/{screen_id}/{leaf}", None)
            if pub is not None:
                pub.undeclare()

    def close(self) -> None:
        for pub in list(self._pubs.values()):
            pub.undeclare()
        self._pubs.clear()
