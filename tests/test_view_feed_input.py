"""What the views of a ``run --workers`` daemon hear over Zenoh is anyone's: a malformed message is refused.

A real Zenoh router and client on loopback, a :class:`~monitor.live.view_feed.ViewFeed` feeding the
real dashboard, read back over HTTP.
"""

from __future__ import annotations

import json
import threading
import time
import urllib.request
from contextlib import contextmanager

import numpy as np
import pytest
import zenoh

from monitor.constants import AlertKind, Level
from monitor.io.contract import MAX_PAYLOAD_BYTES, encode_block
from monitor.live.dashboard import start_dashboard
from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.live.view_feed import ViewFeed
from monitor.records import Alert, CentroidBlock, Features

from .zenoh_helpers import wait_until

T0 = 1765000000.0


@contextmanager
def _feed_and_client(view, **limits):
    """A :class:`ViewFeed` of ``view`` on a Zenoh router (where a ``--workers`` daemon's views live), its
    routes settled, and a client on loopback to publish; leaving closes the feed, then the sessions."""
    port = free_port()
    with zenoh.open(zenoh_config(listen=[loopback(port)], mode="router")) as router, \
            zenoh.open(zenoh_config(connect=[loopback(port)])) as other:
        feed = ViewFeed(router, "screens", [view], **limits)
        time.sleep(1.0)
        try:
            yield feed, other
        finally:
            feed.close()


def _features(sid: str, **changes) -> dict:
    d = {f: None for f in Features.__dataclass_fields__}
    d.update(screen_id=sid, time=T0, state="healthy", reason="", pp={}, phasor={}, noise_rms={}, baseline="model",
             health=0.97, commissioning="", sensors={}, sensor_disagreement={}, group_health={})
    return {**d, **changes}


@pytest.mark.parametrize("bad", [{"health": "bad"}, {"time": "soon"}, {"pp": {"x": "1"}}, {"screen_id": ["x"]},
                                 {"phasor": {"x": [1.0, None]}}, {"commissioning": 3}])
def test_features_of_the_wrong_types_are_refused(bad):
    with pytest.raises(ValueError, match="not features"):
        Features.from_dict(_features("s1", **bad))
    assert Features.from_dict(_features("s1")).health == 0.97


def test_a_malformed_message_on_zenoh_leaves_the_dashboard_of_a_workers_daemon_working():
    dash = start_dashboard(("127.0.0.1", free_port()), None, True)
    with _feed_and_client(dash) as (feed, other):
        other.put("screens/zzz/features", json.dumps(_features("zzz", health="bad")))
        other.put("screens/yyy/features", json.dumps(_features("s9")))  # another screen's id under this key
        alert = Alert("ok", T0, AlertKind.SPRING_FAULT, Level.ALARM, True, "B", None, "0.6", "weak")
        other.put("screens/ok/alerts", json.dumps(alert.to_dict()))  # health a string
        other.put("screens/ok/features", json.dumps(_features("ok")))
        other.put("screens/xxx/centroid", encode_block(CentroidBlock("s7", 0, T0, 1000.0, np.zeros((6, 250)))))
        assert wait_until(lambda: feed.refused + len(dash.view.rows()) >= 5, 10)
        with urllib.request.urlopen(f"{dash.url}api/fleet", timeout=10) as resp:
            fleet = json.loads(resp.read())
    assert [r["id"] for r in fleet["rows"]] == ["ok"] and fleet["rows"][0]["alerts"] == []
    assert feed.refused == 4 and feed.sink_errors == 0


class _Slow:
    """A view that takes its time over every output (a stalled page or client)."""

    def __init__(self):
        self.seen = 0

    def on_outputs(self, outputs):
        time.sleep(0.05)
        self.seen += len(outputs)


def test_a_flood_of_large_messages_is_bounded_in_bytes_and_later_messages_still_reach_the_views():
    slow = _Slow()
    with _feed_and_client(slow, max_bytes=4 << 20) as (feed, other):
        big = json.dumps(_features("flood", reason="x" * 500_000))  # 0.5 MB of features, 200 of them
        for _ in range(200):  # blocking: on a loaded machine Zenoh's own default (drop) lost 191 of them in CI
            other.put("screens/flood/features", big, congestion_control=zenoh.CongestionControl.BLOCK)
            assert feed._queue.bytes <= 4 << 20  # never more than the bound held
        assert wait_until(lambda: feed.dropped > 0, 10)
        other.put("screens/ok/features", json.dumps(_features("ok")))  # another key still has room
        assert wait_until(lambda: feed._queue.qsize() == 0, 30)
    assert slow.seen >= 2 and feed.dropped >= 150  # a quarter of 4 MB on one key: two large ones at a time


class _Kept(_Slow):
    """A slow view that keeps what it was handed and whether it was closed."""

    def __init__(self):
        super().__init__()
        self.blocks, self.closed = 0, 0

    def on_block(self, topic, block, payload):
        self.blocks += 1

    def close(self):
        self.closed += 1


def test_a_payload_over_the_contract_s_size_is_refused_on_every_leaf_and_never_reaches_a_view(caplog):
    kept = _Kept()
    with _feed_and_client(kept) as (feed, other):
        huge = b"x" * (MAX_PAYLOAD_BYTES + 1)
        for leaf in ("centroid", "features", "alerts"):  # blocking: a loaded machine's Zenoh may drop a 16 MB put
            other.put(f"screens/big/{leaf}", huge, congestion_control=zenoh.CongestionControl.BLOCK)
        other.put("screens/ok/features", json.dumps(_features("ok")), congestion_control=zenoh.CongestionControl.BLOCK)
        assert wait_until(lambda: feed.refused + kept.seen >= 4, 20)
    assert feed.refused == 3 and kept.seen == 1 and kept.blocks == 0 and feed.dropped == 0
    assert feed._queue.bytes == 0  # the markers held no payload
    assert f"a payload of {MAX_PAYLOAD_BYTES + 1} bytes (over {MAX_PAYLOAD_BYTES >> 20} MB), never decoded" in caplog.text  # said so, once


class _Held(_Kept):
    """A view held on its first message until ``release`` is set (a stalled client)."""

    def __init__(self):
        super().__init__()
        self.holding, self.release = threading.Event(), threading.Event()

    def on_outputs(self, outputs):
        self.holding.set()
        self.release.wait(30)
        self.seen += len(outputs)


def test_closing_with_a_full_queue_hands_over_every_queued_message_then_closes_the_views():
    held = _Held()
    with _feed_and_client(held, max_queue=8) as (feed, other):
        sent = 60
        for i in range(sent):
            other.put(f"screens/s{i % 12}/features", json.dumps(_features(f"s{i % 12}")))
            if i == 0:
                assert held.holding.wait(10)  # the first is with the view: the queue fills with the next 8
        assert wait_until(lambda: feed.dropped + feed._queue.qsize() == sent - 1, 20)
        assert feed._queue.qsize() == 8  # full: the end must wait for room
        threading.Timer(0.5, held.release.set).start()  # the view moves on while close() (on leaving) waits
    assert not feed._thread.is_alive() and held.closed == 1
    assert held.seen == 9 and held.seen + feed.dropped == sent and feed.refused == 0
