"""The load test's sensors: N screens streamed in real time from pre-encoded payloads (a cheap publisher).

Each screen gets the sample arrays of one of a few simulated screens (encoded once)
and its own header (id, seq, t0 = the wall clock), so the publisher costs a bytes
join and a Zenoh put per block. Screen 0 is faulty (group B at 60 %), the rest
healthy. Run by ``monitor bench --live`` as ``python -m monitor.apps.load_publisher``.
"""

from __future__ import annotations

import sys
import time

import zenoh

from ..io.contract import encode_block
from ..live.transport import open_session, zenoh_config
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate
from ..records import CentroidBlock

__all__ = ["bodies", "publish", "FAULTY", "DISTINCT"]

FAULTY = ("B", 0.6)  # screen 0
DISTINCT = 4  # healthy sample sets, shared round-robin


def bodies(seconds: float) -> list[list[bytes]]:
    """Per distinct screen (the faulty one first), each block's payload after its header."""
    model, out = ScreenModel(), []
    for i in range(DISTINCT + 1):
        fault = FAULTY if i == 0 else (None, 1.0)
        sc = Scenario(duration_s=seconds, fault_group=fault[0], fault_health=fault[1], seed=100 + i)
        out.append([encode_block(b).split(b'"fs": 1000.0', 1)[1] for b in simulate(model, sc)
                    if isinstance(b, CentroidBlock)])
    return out


def publish(endpoint: str, screens: int, seconds: float, prefix: str = "screens") -> int:
    """Stream ``screens`` screens for ``seconds`` at 10 blocks/s each; returns the blocks put."""
    data = bodies(seconds)
    with open_session(zenoh_config(connect=[endpoint])) as session:
        pubs = [session.declare_publisher(f"{prefix}/load{i:05d}/centroid", encoding=zenoh.Encoding.APPLICATION_JSON,
                                          congestion_control=zenoh.CongestionControl.BLOCK) for i in range(screens)]
        time.sleep(1.0)  # let the routes settle
        start, sent = round(time.time(), 1), 0
        for k in range(len(data[0])):
            delay = start + (k + 1) * 0.1 - time.time()
            if delay > 0:
                time.sleep(delay)
            t0 = repr(start + k * 0.1).encode()
            for i, pub in enumerate(pubs):
                body = data[0 if i == 0 else 1 + i % DISTINCT][k]
                pub.put(b'{"screen_id": "load%05d", "seq": %d, "t0": %s, "fs": 1000.0%s' % (i, k, t0, body))
                sent += 1
    return sent


if __name__ == "__main__":
    print(publish(sys.argv[1], int(sys.argv[2]), float(sys.argv[3])))
