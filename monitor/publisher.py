"""The simulated sensor on Zenoh: CentroidBlocks of one or more screens, paced in real time."""

from __future__ import annotations

import sys
import threading
import time

import zenoh

from .cli_common import session_from_args
from .contract import DEFAULT_PREFIX, encode_block, key
from .model import ScreenModel
from .simulator import simulate_fleet


def stream(session: zenoh.Session, model: ScreenModel, scenarios: list, prefix: str = DEFAULT_PREFIX,
           speed: float = 1.0, stop: threading.Event | None = None) -> int:
    """Publish every block when its last sample is due (``speed`` × real time; 0: at once).

    Returns the number of blocks published. Publishers are declared once per screen.
    """
    pubs = {sc.screen_id: session.declare_publisher(
        key(prefix, sc.screen_id, "centroid"), encoding=zenoh.Encoding.APPLICATION_JSON,
        congestion_control=zenoh.CongestionControl.BLOCK) for sc in scenarios}
    start_wall, start_t = time.monotonic(), min(sc.t0 for sc in scenarios)
    n = 0
    try:
        for b in simulate_fleet(model, scenarios):
            if stop is not None and stop.is_set():
                break
            if speed > 0:
                delay = start_wall + (b.t_end - start_t) / speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            pubs[b.screen_id].put(encode_block(b))
            n += 1
    finally:
        linger()
        for p in pubs.values():
            p.undeclare()
    return n


def linger(seconds: float = 0.5) -> None:
    """Give the transmit queue time to drain: closing a session drops what is still queued."""
    time.sleep(seconds)


def publish(model: ScreenModel, scenarios: list, args) -> int:
    """``monitor simulate`` without ``--out``: stream over a Zenoh session until done or Ctrl-C."""
    with zenoh.open(session_from_args(args)) as session:
        ids = ", ".join(sc.screen_id for sc in scenarios)
        print(f"publishing {ids} on {args.prefix}/<id>/centroid at {args.speed:g}x real time", file=sys.stderr)
        try:
            n = stream(session, model, scenarios, args.prefix, args.speed)
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return 130
    print(f"published {n} blocks", file=sys.stderr)
    return 0
