"""Which raw blocks the daemon records: all of some screens, and the rest only around their alerts.

A screen recorded continuously (``continuous(screen_id)``, e.g. ``monitor run --record-raw``'s
key expression) has every raw block written at once. For every other screen, :class:`RawRing`
holds the last ``ring_s`` seconds of sample time (by the blocks' t0, never the wall clock) in
memory; an alert on the screen (raised or cleared) hands them back to be written, in order, and
opens a window: the screen's raw blocks are written at once up to ``ring_s`` after its last alert.
The ring is bounded in bytes per screen and overall; what it has to drop for room (the oldest
blocks first, across screens) is counted in ``dropped``. Raw blocks are what the recorder writes
on topics ending in :data:`RAW_LEAVES`; everything else passes.

>>> ring = RawRing(lambda sid: sid.startswith("north-"), ring_s=1.0, label="north-$*")
>>> def put(sid, t0): return ring.route((f"screens/{sid}/centroid", t0, b"x", 0, "json"))
>>> put("north-1", 0.0), ring.route(("screens/s1/features", 0.0, b"", 0, "json"))
(True, True)
>>> [put("s1", t) for t in (0.0, 0.5, 1.0, 1.5)]  # held: nothing written
[False, False, False, False]
>>> [m[1] for m in ring.on_alert("s1", 1.6)]  # the last second of sample time, in order
[0.5, 1.0, 1.5]
>>> put("s1", 2.5), put("s1", 2.7), [m[1] for m in ring.on_alert("s1", 3.0)], put("s1", 4.0), put("s1", 4.1)
(True, False, [2.7], True, False)
>>> ring.describe(), ring.flushed, ring.dropped, ring.held_bytes
({'continuous': 'north-$*', 'ring_s': '1'}, 4, 0, 1)

Bounded in bytes: the oldest blocks go first, counted, here 2 of 4 (3 bytes each, 6 at most):

>>> small = RawRing(lambda sid: False, ring_s=60.0, screen_bytes=6, total_bytes=100)
>>> [small.route(("p/a/accel", t, b"abc", 0, "json")) for t in (1.0, 2.0, 3.0, 4.0)]
[False, False, False, False]
>>> [m[1] for m in small.on_alert("a", 4.0)], small.dropped
([3.0, 4.0], 2)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

__all__ = ["RawRing", "Message", "RAW_LEAVES", "POLICY_METADATA"]

RAW_LEAVES = frozenset({"centroid", "accel", "fused", "rejected", "rejected_accel"})  # <prefix>/<id>/<leaf>
POLICY_METADATA = "raw_policy"  # the MCAP metadata record naming the policy of the file's raw blocks
Message = tuple[str, float, bytes, int, str]  # topic, log time (the block's t0), payload, seq, encoding
_MAX_SCREENS = 4096  # screen ids kept in mind; beyond, those with nothing held and no window open are forgotten


class _Held:
    __slots__ = ("screen", "t0", "size", "msg")

    def __init__(self, screen: "_Screen", t0: float, msg: Message):
        self.screen, self.t0, self.size = screen, t0, len(msg[2])
        self.msg: Message | None = msg  # None: no longer held


class _Screen:
    __slots__ = ("held", "bytes", "latest", "open_until")

    def __init__(self) -> None:
        self.held: deque[_Held] = deque()
        self.bytes, self.latest, self.open_until = 0, float("-inf"), float("-inf")


class RawRing:
    """The raw blocks of the screens not recorded continuously: held, or written around alerts.

    Not thread-safe: its owner (:class:`~monitor.io.rotating.RotatingRecorder`) holds its lock.
    """

    def __init__(self, continuous: Callable[[str], bool], ring_s: float = 60.0, screen_bytes: int = 32 << 20,
                 total_bytes: int = 1 << 30, label: str = ""):
        self.continuous, self.ring_s, self.label = continuous, ring_s, label
        self.screen_bytes, self.total_bytes = screen_bytes, total_bytes
        self.held_bytes = self.dropped = self.flushed = 0
        self._kind: dict[str, bool] = {}  # screen id: recorded continuously (asked once)
        self._screens: dict[str, _Screen] = {}
        self._order: deque[_Held] = deque()  # every screen's held blocks, oldest first (and some no longer held)
        self._alive = 0

    def describe(self) -> dict[str, str]:
        """The policy as the :data:`POLICY_METADATA` record states it."""
        return {"continuous": self.label, "ring_s": f"{self.ring_s:g}"}

    def route(self, msg: Message) -> bool:
        """True: write ``msg`` now; False: the ring holds it."""
        topic, t0 = msg[0], msg[1]
        end = topic.rfind("/")
        if topic[end + 1:] not in RAW_LEAVES:
            return True
        sid = topic[topic.rfind("/", 0, end) + 1:end]
        if self._continuous(sid):
            return True
        s = self._screen(sid)
        s.latest = max(s.latest, t0)
        if t0 <= s.open_until:
            return True
        self._hold(s, t0, msg)
        return False

    def on_alert(self, screen_id: str, t: float) -> list[Message]:
        """An alert of sample time ``t`` on ``screen_id``: what the ring held of it, to write now, in order."""
        if self._continuous(screen_id):
            return []
        s = self._screen(screen_id)
        s.open_until = max(s.open_until, t + self.ring_s)
        out = [h.msg for h in s.held if h.msg is not None]  # a screen's deque holds only held blocks
        for h in s.held:
            h.msg = None
        self._alive -= len(s.held)
        self.held_bytes -= s.bytes
        s.held.clear()
        s.bytes = 0
        self.flushed += len(out)
        return out

    def _continuous(self, sid: str) -> bool:
        kind = self._kind.get(sid)
        if kind is None:
            if len(self._kind) >= _MAX_SCREENS:
                self._kind.clear()
            kind = self._kind[sid] = self.continuous(sid)
        return kind

    def _screen(self, sid: str) -> _Screen:
        s = self._screens.get(sid)
        if s is None:
            if len(self._screens) >= _MAX_SCREENS:
                self._screens = {k: v for k, v in self._screens.items() if v.held or v.open_until >= v.latest}
            s = self._screens[sid] = _Screen()
        return s

    def _hold(self, s: _Screen, t0: float, msg: Message) -> None:
        h = _Held(s, t0, msg)
        s.held.append(h)
        self._order.append(h)
        s.bytes += h.size
        self.held_bytes += h.size
        self._alive += 1
        while s.held and s.held[0].t0 < s.latest - self.ring_s:
            self._drop(s)  # older than the ring: its normal end
        while s.bytes > self.screen_bytes:
            self._drop(s, counted=True)
        while self.held_bytes > self.total_bytes:
            oldest = self._order.popleft()
            if oldest.msg is not None:  # the oldest held block of its screen
                self._drop(oldest.screen, counted=True)
        if len(self._order) > 2 * self._alive + 1024:  # blocks no longer held, behind one still held
            self._order = deque(h for h in self._order if h.msg is not None)

    def _drop(self, s: _Screen, counted: bool = False) -> None:
        h = s.held.popleft()
        h.msg = None
        s.bytes -= h.size
        self.held_bytes -= h.size
        self._alive -= 1
        self.dropped += counted
