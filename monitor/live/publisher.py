"""The simulated sensor on Zenoh: CentroidBlocks of one or more screens, paced in real time."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import zenoh

from ..io.codec import encode, leaf_of, zenoh_encoding
from ..io.contract import DEFAULT_PREFIX, key
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate_fleet

__all__ = ["PacedPublisher", "Delivery", "stream", "LINGER_S"]

LINGER_S = 0.5  # closing a session drops what is still queued: give the queue time to drain
MATCH_GRACE_S = 0.25  # a new publisher learns of the subscribers behind a router a few ms late: held this long


class Delivery(int):
    """Blocks put (the number itself) and ``unmatched``: how many of them no subscriber was there to take.

    Zenoh's matching status says whether any subscriber matches the key at the moment of the put;
    a block put while none did was delivered to no one. A new key's publisher learns of the subscribers
    behind a router a moment later: the blocks it puts in its first ``MATCH_GRACE_S`` before it matches
    count as unheard only if it still matches no subscriber after them.
    """

    unmatched: int

    def __new__(cls, sent: int, unmatched: int = 0) -> "Delivery":
        obj = super().__new__(cls, sent)
        obj.unmatched = unmatched
        return obj

    @property
    def matched(self) -> int:
        return int(self) - self.unmatched

    @property
    def nobody(self) -> bool:
        """Blocks were put and no subscriber took any."""
        return self > 0 and self.matched == 0

    def describe(self) -> str:
        """``20 blocks``, with what was put while no subscriber listened."""
        if self.nobody:
            return f"{int(self)} blocks, no subscriber was listening"
        late = f", {self.unmatched} of them while no subscriber was listening" if self.unmatched else ""
        return f"{int(self)} blocks{late}"


class PacedPublisher:
    """Puts payloads on their keys, each when its own time is due (``speed`` × real time; 0: at once).

    Publishers are declared once per key and reused; ``close`` lets the queue drain, then undeclares.
    """

    def __init__(self, session: zenoh.Session, speed: float = 1.0):
        self.session, self.speed = session, speed
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._start: tuple[float, float] | None = None  # (wall, data time) of the first put
        self.sent = 0
        self.unmatched = 0  # put while no subscriber matched the key
        self._young: dict[str, tuple[float, int]] = {}  # key: (its publisher's declaring time, blocks put unmatched)

    def put(self, k: str, due: float, payload: bytes, encoding: str = "json") -> None:
        """Publish ``payload`` on ``k`` once data time ``due`` (s) has come, with the Zenoh encoding
        of its block ``encoding`` (``json``: ``application/json``, ``protobuf``)."""
        if self._start is None:
            self._start = (time.monotonic(), due)
        if self.speed > 0:
            delay = self._start[0] + (due - self._start[1]) / self.speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        pub = self._pubs.get(k)
        if pub is None:
            pub = self._pubs[k] = self.session.declare_publisher(
                k, encoding=zenoh.Encoding.APPLICATION_JSON, congestion_control=zenoh.CongestionControl.BLOCK)
            self._young[k] = (time.monotonic(), 0)
        self._count(k, _matching(pub))
        pub.put(payload, encoding=None if encoding == "json" else zenoh_encoding(encoding))
        self.sent += 1

    def _count(self, k: str, matching: bool) -> None:
        """Count a put on ``k`` unmatched, or hold it while the key's publisher is young (see :class:`Delivery`)."""
        young = self._young.get(k)
        if young is None:
            self.unmatched += not matching
        elif matching or time.monotonic() - young[0] >= MATCH_GRACE_S:
            del self._young[k]
            self.unmatched += 0 if matching else young[1] + 1  # matched now: those held were heard
        else:
            self._young[k] = (young[0], young[1] + 1)

    @property
    def delivery(self) -> Delivery:
        return Delivery(self.sent, self.unmatched)

    def close(self) -> None:
        time.sleep(LINGER_S)
        for k, (_, held) in self._young.items():
            self.unmatched += 0 if _matching(self._pubs[k]) else held
        self._young.clear()
        for p in self._pubs.values():
            p.undeclare()
        self._pubs.clear()

    def __enter__(self) -> "PacedPublisher":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _matching(pub: zenoh.Publisher) -> bool:
    status = pub.matching_status  # a MatchingStatus (the stubs say bool)
    return bool(getattr(status, "matching", status))


def stream(session: zenoh.Session, model: ScreenModel, scenarios: Sequence[Scenario], prefix: str = DEFAULT_PREFIX,
           speed: float = 1.0, stop: threading.Event | None = None, encoding: str = "json") -> Delivery:
    """Publish every block when its last sample is due, in ``encoding`` (``json`` or ``protobuf``);
    returns the number of blocks published."""
    with PacedPublisher(session, speed) as out:
        for b in simulate_fleet(model, list(scenarios)):
            if stop is not None and stop.is_set():
                break
            out.put(key(prefix, b.screen_id, leaf_of(b)), b.t_end, encode(b, encoding), encoding)
    return out.delivery
