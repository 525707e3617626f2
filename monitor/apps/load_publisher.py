"""The load test's sensors: N screens streamed in real time from pre-encoded payloads (a cheap publisher).

Each screen gets the sample arrays of one of a few simulated screens (encoded once)
and its own header (id, seq, t0 = the wall clock), so the publisher costs a bytes
join and a Zenoh put per block. In protobuf the header is a message of its own,
put after the pre-encoded block: where a field comes twice the last one counts, so
the two make one ``vibscreen.CentroidBlock`` with this screen's header. Screen 0 is faulty (group B at 60 %), the
rest healthy. Run by ``monitor bench --live`` as
``python -m monitor.apps.load_publisher ENDPOINT SCREENS SECONDS [ENCODING [SPEED]]``.

>>> from monitor.io.protobuf_codec import parse_block_pb
>>> b = parse_block_pb(_join("protobuf", _header("protobuf", 3, 7, 1765000000.5), bodies(1.0, "protobuf")[0][0]))
>>> b.screen_id, b.seq, b.t0, b.fs, b.data.shape
('load00003', 7, 1765000000.5, 1000.0, (6, 100))
"""

from __future__ import annotations

import sys
import time

import zenoh

from ..io.codec import encode, zenoh_encoding
from ..io.protobuf_codec import CentroidBlockMessage
from ..live.publisher import LINGER_S
from ..live.transport import open_session, zenoh_config
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate
from ..records import CentroidBlock

__all__ = ["bodies", "publish", "FAULTY", "DISTINCT"]

FAULTY = ("B", 0.6)  # screen 0
DISTINCT = 4  # healthy sample sets, shared round-robin


def bodies(seconds: float, encoding: str = "json") -> list[list[bytes]]:
    """Per distinct screen (the faulty one first), each block's payload after its header."""
    model, out = ScreenModel(), []
    for i in range(DISTINCT + 1):
        fault = FAULTY if i == 0 else (None, 1.0)
        sc = Scenario(duration_s=seconds, fault_group=fault[0], fault_health=fault[1], seed=100 + i)
        blocks = [b for b in simulate(model, sc) if isinstance(b, CentroidBlock)]
        out.append([encode(b).split(b'"fs": 1000.0', 1)[1] if encoding == "json" else encode(b, "protobuf")
                    for b in blocks])
    return out


def _header(encoding: str, i: int, seq: int, t0: float) -> bytes:
    if encoding == "json":
        return b'{"screen_id": "load%05d", "seq": %d, "t0": %s, "fs": 1000.0' % (i, seq, repr(t0).encode())
    return CentroidBlockMessage(screen_id=f"load{i:05d}", seq=seq, t0=t0, fs=1000.0).SerializeToString()


def _join(encoding: str, header: bytes, body: bytes) -> bytes:
    return header + body if encoding == "json" else body + header


def publish(endpoint: str, screens: int, seconds: float, prefix: str = "screens", encoding: str = "json",
            speed: float = 1.0) -> int:
    """Stream ``screens`` screens for ``seconds`` of sample time at 10 blocks/s each in ``encoding``, ``speed``
    times faster than real time (above 1 the sample time starts ``seconds`` in the past, so no block is
    from the future); returns the blocks put."""
    data = bodies(seconds, encoding)
    with open_session(zenoh_config(connect=[endpoint])) as session:
        pubs = [session.declare_publisher(f"{prefix}/load{i:05d}/centroid", encoding=zenoh_encoding(encoding),
                                          congestion_control=zenoh.CongestionControl.BLOCK) for i in range(screens)]
        time.sleep(1.0)  # let the routes settle
        wall, sent = time.time(), 0
        start = round(wall - (seconds if speed > 1 else 0.0), 1)
        for k in range(len(data[0])):
            delay = wall + (k + 1) * 0.1 / speed - time.time()
            if delay > 0:
                time.sleep(delay)
            for i, pub in enumerate(pubs):
                body = data[0 if i == 0 else 1 + i % DISTINCT][k]
                pub.put(_join(encoding, _header(encoding, i, k, start + k * 0.1), body))
                sent += 1
        time.sleep(LINGER_S)  # closing the session drops what is still queued (a loaded daemon's last blocks)
    return sent


if __name__ == "__main__":
    print(publish(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), encoding=(sys.argv[4:] or ["json"])[0],
                  speed=float((sys.argv[5:] or ["1"])[0])))
