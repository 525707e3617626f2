"""The live Foxglove WebSocket server (``monitor run --foxglove``) against a real daemon on real Zenoh.

The client speaks the Foxglove WebSocket protocol itself (``websockets``): serverInfo, advertise,
subscribe, binary message data. The SDK's server names it ``foxglove.sdk.v1`` (the same messages
as ``foxglove.websocket.v1``, renamed; it refuses the old name).
"""

import asyncio
import json
import re
import socket
import struct
import subprocess
import sys
import threading
from collections import defaultdict
from pathlib import Path

import websockets

from monitor.constants import CHANNELS
from monitor.io.contract import key
from monitor.io.reader import RecordingReader
from monitor.io.recorder import LOG_TOPIC, ns
from monitor.io.schemas import BY_LEAF
from monitor.live.foxglove_view import FoxgloveView
from monitor.live.publisher import stream
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario

from .zenoh_helpers import live_monitor

T0 = 1765000000.0
PROTOCOL = "foxglove.sdk.v1"


async def _listen(url: str, enough, connected, timeout: float = 60.0):
    """Subscribe to every advertised channel; collect (channel, timestamp, JSON) until ``enough(got)``.

    ``connected()`` is called once the server has said hello (the tests start their streams then).
    """
    got: dict[str, list[tuple[int, dict]]] = defaultdict(list)
    channels: dict[int, dict] = {}
    subs: dict[int, dict] = {}
    async with websockets.connect(url, subprotocols=[PROTOCOL]) as ws:
        assert ws.subprotocol == PROTOCOL
        info = json.loads(await ws.recv())
        assert info["op"] == "serverInfo" and info["name"] == "vibscreen-monitor"
        connected()
        async with asyncio.timeout(timeout):
            while not enough(got):
                frame = await ws.recv()
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        fresh = [ch for ch in msg["channels"] if ch["id"] not in channels]
                        new = [{"id": len(subs) + i + 1, "channelId": ch["id"]} for i, ch in enumerate(fresh)]
                        for s, ch in zip(new, fresh):
                            channels[ch["id"]], subs[s["id"]] = ch, ch
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    elif msg["op"] == "status" and (m := re.fullmatch(r"Unknown channel ID: (\d+)", msg["message"])):
                        # the SDK sends an advertise before it books the channel for the client: a quick
                        # subscription can be refused, so ask again
                        await asyncio.sleep(0.05)
                        retry = {"id": len(subs) + 1, "channelId": int(m.group(1))}
                        subs[retry["id"]] = channels[retry["channelId"]]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [retry]}))
                elif frame[0] == 1:  # message data: opcode, subscription id (u32), log time (u64 ns), payload
                    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                    got[subs[sub_id]["topic"]].append((log_time, json.loads(frame[13:])))
    return channels, got


def _fault_seen(got) -> bool:
    return (any(a["kind"] == "spring_fault" and a["active"] for _, a in got["screens/b65/alerts"])
            and len(got["screens/b65/features"]) >= 5 and bool(got["monitor/log"]))


def test_foxglove_client_sees_signals_features_and_alerts_as_recorded(tmp_path):
    sc = Scenario(screen_id="b65", duration_s=40, fault_group="B", fault_health=0.65, seed=1, t0=T0)
    view = FoxgloveView("127.0.0.1", 0, "screens")
    with live_monitor(tmp_path, sinks=[view]) as (mon, s):
        sender = threading.Thread(target=stream, args=(s, ScreenModel(), [sc]), kwargs={"speed": 4.0})
        try:
            channels, got = asyncio.run(_listen(f"ws://127.0.0.1:{view.port}", _fault_seen, sender.start))
        finally:
            if sender.ident is not None:  # started
                sender.join()
        assert mon.wait_idle(30)
    # advertised: the screen's three topics and the log, with the recordings' schemas
    by_topic = {ch["topic"]: ch for ch in channels.values()}
    assert set(by_topic) == {"screens/b65/centroid", "screens/b65/features", "screens/b65/alerts", "monitor/log"}
    for topic, ch in by_topic.items():
        name, schema = BY_LEAF[topic.rsplit("/", 1)[-1]]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("json", name, "jsonschema")
        assert json.loads(ch["schema"]) == schema
    # the signals: blocks as sent, stamped with their first sample's time
    blocks = got["screens/b65/centroid"]
    assert blocks and all(ts == ns(b["t0"]) and b["screen_id"] == "b65" and len(b["x"]) == 100 for ts, b in blocks)
    # features and alerts: the very messages the daemon recorded
    recorded = defaultdict(list)
    for m in (m for f in tmp_path.glob("*.mcap") for m in RecordingReader(f)):
        recorded[(m.topic, m.log_time_ns)].append(json.loads(m.data))
    for topic in ("screens/b65/features", "screens/b65/alerts", "monitor/log"):
        assert got[topic] and all(body in recorded[(topic, ts)] for ts, body in got[topic])
    faulty = [f for _, f in got["screens/b65/features"] if f["state"] == "faulty"]
    assert faulty and {f["location"] for f in faulty} == {"B"}
    assert any(e["name"] == "b65" and e["level"] >= 3 for _, e in got["monitor/log"])
    view.close()  # the daemon's stop closed it already: a second close does nothing


def test_an_accelerometer_screen_shows_its_readings_and_their_fusion(tmp_path):
    from dataclasses import replace

    from monitor.physics.accelerometers import default_layout

    sc = replace(Scenario(screen_id="acc", duration_s=12, seed=2, t0=T0), accel=default_layout())
    view = FoxgloveView("127.0.0.1", 0, "screens")
    with live_monitor(tmp_path, sinks=[view]) as (mon, s):
        sender = threading.Thread(target=stream, args=(s, ScreenModel(), [sc]), kwargs={"speed": 4.0})
        try:
            channels, got = asyncio.run(_listen(f"ws://127.0.0.1:{view.port}",
                                                lambda g: g["screens/acc/accel"] and g["screens/acc/fused"],
                                                sender.start))
        finally:
            if sender.ident is not None:  # started
                sender.join()
    names = {ch["topic"]: ch["schemaName"] for ch in channels.values()}
    assert names == {"screens/acc/accel": "vibscreen.AccelBlock", "screens/acc/fused": "vibscreen.CentroidBlock",
                     "screens/acc/features": "vibscreen.Features", "screens/acc/alerts": "vibscreen.Alert",
                     "monitor/log": "foxglove.Log"}
    assert all(len(b["sensors"]) == 4 and ts == ns(b["t0"]) for ts, b in got["screens/acc/accel"])
    assert all(len(b["theta_z"]) == 100 and b["screen_id"] == "acc" for _, b in got["screens/acc/fused"])


def test_foxglove_server_stops_with_the_daemon(tmp_path):
    view = FoxgloveView("127.0.0.1", 0, "screens")
    with live_monitor(tmp_path, sinks=[view]):
        with socket.create_connection(("127.0.0.1", view.port), timeout=5):
            pass
    try:
        socket.create_connection(("127.0.0.1", view.port), timeout=5).close()
        refused = False
    except ConnectionRefusedError:
        refused = True
    assert refused


def test_run_foxglove_port_in_use_and_bad_address_are_one_line(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for arg, says in ((f"127.0.0.1:{port}", "Address already in use"), ("127.0.0.1:99999", "port from 1 to 65535"),
                          ("no port", "expected HOST:PORT")):
            r = subprocess.run([sys.executable, "-m", "monitor", "run", "--no-record", "--listen", "tcp/127.0.0.1:0",
                                "--foxglove", arg], capture_output=True, text=True, timeout=60)
            assert r.returncode == 2, r.stderr
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and "--foxglove" in lines[0], r.stderr
            assert says in lines[0]


def _message_paths(config: dict) -> list[str]:
    """Every message path a panel of the layout reads (numbers are reference lines, not paths)."""
    out = [p["value"] for p in config.get("paths", [])]
    out += [config[k] for k in ("topicPath", "topicToRender") if k in config]
    return [p for p in out if not p.replace(".", "", 1).isdigit()]


def test_layout_reads_only_recorded_topics_and_fields():
    layout = json.loads((Path(__file__).parent.parent / "docs" / "foxglove-layout.json").read_text(encoding="utf-8"))
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, none missing
    seen = set()
    for config in panels.values():
        for path in _message_paths(config):
            topic, _, fields = path.partition(".")
            leaf = "log" if topic == LOG_TOPIC else topic.rsplit("/", 1)[-1]
            assert topic == LOG_TOPIC or topic == key("screens", "feeder-1", leaf), path
            schema = BY_LEAF[leaf][1]
            for name in filter(None, fields.split(".")):
                if "properties" in schema:
                    schema = schema["properties"][name]  # a KeyError: no such field
                else:  # pp, noise_rms: one number per channel
                    assert name in CHANNELS, path
                    schema = schema["additionalProperties"]
            seen.add(leaf)
    assert seen == {"centroid", "features", "alerts", "log"}
