"""Protobuf CentroidBlocks beside JSON: the .proto, parsing and its refusals, a daemon taking both at once
over real Zenoh, its MCAP recording read as Foxglove reads it, replay and ``replay --publish``."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import zenoh
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from monitor.constants import CHANNELS
from monitor.errors import InvalidBlock
from monitor.io.codec import encode, encoding_of, parse
from monitor.io.contract import key
from monitor.io.protobuf_codec import CentroidBlockMessage, MESSAGE_NAME, file_descriptor
from monitor.io.reader import RecordingReader
from monitor.io.replay import replay
from monitor.apps.simulate import write_simulation
from monitor.live.publisher import PacedPublisher
from monitor.live.transport import free_port, loopback, zenoh_config
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate, simulate_fleet
from monitor.records import AccelBlock

from .zenoh_helpers import Collector, live_monitor, settle, wait_until

MODEL = ScreenModel()
T0 = 1765000000.0
PROTO = "monitor/io/vibscreen.proto"
EXACT = ("state", "reason", "location", "side", "location_paper", "baseline", "commissioning")
CLOSE = ("health", "frequency_hz", "mass_factor", "force_scale", "pp")  # float32: 1e-6
# Eq. 13, Δχ², misfit and residual noise are ratios or differences of nearly equal numbers: float32's
# rounding shows more there
LOOSE = ("health_paper", "evidence", "location_margin", "misfit", "as_built_deviation", "health_sigma",
         "noise_rms", "phasor")


def _pb(**fields) -> bytes:
    base = {"screen_id": "s1", "seq": 1, "t0": T0, "fs": 1000.0, **{c: [0.001] * 10 for c in CHANNELS}}
    base.update(fields)
    return CentroidBlockMessage(**{k: v for k, v in base.items() if v is not None}).SerializeToString()


def _json(**fields) -> bytes:
    base = {"screen_id": "s1", "seq": 1, "t0": T0, "fs": 1000.0, **{c: [0.001] * 10 for c in CHANNELS}}
    base.update(fields)
    return json.dumps({k: v for k, v in base.items() if v is not None}).encode()


def _reason(leaf, payload, encoding):
    with pytest.raises(InvalidBlock) as err:
        parse(leaf, payload, encoding)
    return err.value.reason


def test_the_proto_file_compiles_to_the_descriptor_the_code_builds(tmp_path):
    out = tmp_path / "fds.binpb"
    subprocess.run([sys.executable, "-m", "grpc_tools.protoc", "-I", "monitor/io", f"--descriptor_set_out={out}",
                    PROTO], check=True, capture_output=True)
    (compiled,) = descriptor_pb2.FileDescriptorSet.FromString(out.read_bytes()).file
    for field in compiled.message_type[0].field:
        field.ClearField("json_name")  # protoc adds the JSON names; the runtime descriptor leaves them out
    assert compiled == file_descriptor()


def test_a_block_round_trips_as_float32():
    blocks = list(simulate(MODEL, Scenario(duration_s=0.3, fault_group="C", fault_health=0.5, t0=T0, seed=2)))
    for b in blocks:
        got = parse("centroid", encode(b, "protobuf"), "protobuf")
        assert (got.screen_id, got.seq, got.t0, got.fs) == (b.screen_id, b.seq, b.t0, b.fs)
        assert np.array_equal(got.data, b.data.astype(np.float32).astype(float))
        assert np.allclose(got.data, b.data, rtol=1e-7, atol=0)
    assert len(encode(blocks[0], "protobuf")) < len(encode(blocks[0])) / 2


@pytest.mark.parametrize("fields, reason", [
    ({"screen_id": "s 1"}, "bad_screen_id"),
    ({"screen_id": None}, "bad_screen_id"),
    ({"seq": None}, "bad_seq"),
    ({"seq": 2**63}, "bad_seq"),
    ({"t0": None}, "bad_t0"),
    ({"t0": 2e10}, "bad_t0"),
    ({"t0": 1.0}, "bad_t0"),
    ({"t0": math.nan}, "bad_t0"),
    ({"fs": 10.0}, "bad_fs"),
    ({"fs": math.inf}, "bad_fs"),
    ({"x": [0.0] * 9}, "bad_length"),
    ({"theta_z": None}, "bad_length"),
    ({c: [0.0] * 10_001 for c in CHANNELS}, "bad_length"),
    ({"y": [0.0] * 9 + [math.nan]}, "non_finite"),
    ({"z": [math.inf] * 10}, "non_finite"),
    ({"theta_x": [2e6] * 10}, "bad_value"),
])
def test_bad_protobuf_blocks_are_refused_for_the_reasons_json_gives(fields, reason):
    assert _reason("centroid", _pb(**fields), "protobuf") == reason
    as_json = _json(**fields)
    if b"NaN" not in as_json and b"Infinity" not in as_json:  # JSON has no such literals to compare with
        assert _reason("centroid", as_json, "json") == reason


def test_bytes_that_are_not_the_message_and_wrong_encodings_are_refused():
    rng = np.random.default_rng(5)
    garbage = [bytes(rng.integers(0, 256, n, dtype=np.uint8)) for n in (1, 7, 300)] + [b"\xff" * 20, _pb()[:-3]]
    assert {_reason("centroid", g, "protobuf") for g in garbage} == {"bad_protobuf"}
    assert _reason("centroid", b"\x00" * (17 << 20), "protobuf") == "too_large"
    assert _reason("centroid", _json(), "protobuf") == "bad_protobuf"  # JSON sent as protobuf
    assert _reason("centroid", _pb(), "json") == "bad_json"  # and the other way round
    assert _reason("accel", _pb(), "protobuf") == "bad_encoding"  # AccelBlocks are JSON only
    other = encoding_of("application/protobuf;acme.Block")
    assert _reason("centroid", _pb(), other) == "bad_encoding"
    with pytest.raises(ValueError, match="json only"):
        encode(AccelBlock("s1", 0, T0, 1000.0, ("a",), np.zeros((1, 3)), np.zeros((1, 3, 4))), "protobuf")


def _close(a, b, rtol):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rtol) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=rtol, abs_tol=1e-15)
    return a == b


def _same_analysis(json_features, pb_features):
    assert len(json_features) == len(pb_features) > 5
    for fj, fp in zip(json_features, pb_features):
        assert all(fj[k] == fp[k] for k in EXACT), (fj, fp)
        assert all(_close(fj[k], fp[k], 1e-6) for k in CLOSE), (fj, fp)
        assert all(_close(fj[k], fp[k], 2e-5) for k in LOOSE), (fj, fp)


BAD = [_pb(screen_id="p", x=[0.0] * 3), _pb(screen_id="p", y=[math.nan] * 10),
       _pb(screen_id="p", t0=3e10), b"\x0a\x01p\xff\xff\xff"]


def test_a_daemon_takes_a_json_and_a_protobuf_screen_at_once(tmp_path):
    """Screens j (JSON) and p (protobuf) carry the same data; bad protobuf payloads come first on p's key."""
    scenarios = [Scenario(screen_id=sid, duration_s=30, fault_group="B", fault_health=0.65, onset_s=5, seed=3,
                          t0=T0) for sid in ("j", "p")]
    with live_monitor(tmp_path) as (mon, s):
        got = Collector(s)
        with PacedPublisher(s, speed=0) as out:
            for payload in BAD:
                out.put("screens/p/centroid", T0, payload, "protobuf")
            for b in simulate_fleet(MODEL, scenarios):
                enc = "protobuf" if b.screen_id == "p" else "json"
                out.put(key("screens", b.screen_id, "centroid"), b.t_end, encode(b, enc), enc)
        assert settle(mon, out.delivery)
        assert got.wait(lambda c: len(c.features) == mon.counters.published["features"] > 0, 20)
        rejected = dict(mon.pipeline.rejected)
        features = {sid: [f for f in got.features if f["screen_id"] == sid] for sid in ("j", "p")}
        alerts = {sid: [a for a in got.alerts if a["screen_id"] == sid] for sid in ("j", "p")}
    assert rejected == {"bad_length": 1, "non_finite": 1, "bad_t0": 1, "bad_protobuf": 1}
    _same_analysis(features["j"], features["p"])
    assert [a["level"] for a in alerts["p"]] == [a["level"] for a in alerts["j"]] == ["alarm"]
    files = mon.recorder.files
    _check_foxglove_reads(files, "screens/p/centroid", 300)
    result = replay(files)  # the recording (both encodings) replays to what the daemon published
    assert [a.to_dict() for a in result.alerts if a.screen_id == "p"] == alerts["p"]
    assert [f.to_dict() for f in result.features if f.screen_id == "p"] == features["p"]
    assert [f.to_dict() for f in result.features if f.screen_id == "j"] == features["j"]


def _check_foxglove_reads(files, topic, at_least):
    """The protobuf channel as Foxglove takes it: a protobuf schema that is a FileDescriptorSet holding
    vibscreen.CentroidBlock, decoded by mcap-protobuf-support's decoder factory."""
    decoded = []
    for path in files:
        with open(path, "rb") as f:
            for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=[topic]):
                assert (schema.name, schema.encoding, channel.message_encoding) == (MESSAGE_NAME, "protobuf", "protobuf")
                fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                assert [m.name for fd in fds.file for m in fd.message_type] == ["CentroidBlock"]
                decoded.append(msg)
    assert len(decoded) >= at_least
    assert all(len(m.x) == len(m.theta_z) == 100 and m.screen_id == "p" for m in decoded)
    assert [m.seq for m in decoded[:3]] == [0, 1, 2]
    assert max(abs(v) for v in decoded[-1].y) > 1e-4  # the screen's motion, in metres


def test_simulate_and_replay_publish_keep_the_recordings_encoding(tmp_path):
    src = tmp_path / "pb.mcap"
    sim = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--out", str(src), "--duration", "3",
                          "--t0", str(T0), "--encoding", "protobuf", "--screen", "q"],
                         capture_output=True, text=True, timeout=120)
    assert sim.returncode == 0, sim.stderr
    assert {m.encoding for m in RecordingReader(src) if m.topic.endswith("/centroid")} == {"protobuf"}
    port = free_port()
    got = []
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as s:
        sub = s.declare_subscriber("screens/*/centroid",
                                   lambda x: got.append((str(x.encoding), x.payload.to_bytes())))
        proc = subprocess.run([sys.executable, "-m", "replay", str(src), "--publish", "--speed", "0",
                               "--connect", loopback(port)], capture_output=True, text=True, timeout=120)
        wait_until(lambda: len(got) >= 30)
        sub.undeclare()
    assert proc.returncode == 0, proc.stderr
    assert {enc for enc, _ in got} == {"application/protobuf;vibscreen.CentroidBlock"}
    assert [parse("centroid", p, encoding_of(e)).seq for e, p in got] == list(range(30))


def test_simulate_live_publishes_protobuf(tmp_path):
    port = free_port()
    got = []
    with zenoh.open(zenoh_config(listen=[loopback(port)])) as s:
        sub = s.declare_subscriber("screens/*/centroid", lambda x: got.append(str(x.encoding)))
        proc = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--duration", "1", "--speed", "0",
                               "--encoding", "protobuf", "--connect", loopback(port)],
                              capture_output=True, text=True, timeout=120)
        wait_until(lambda: len(got) >= 10)
        sub.undeclare()
    assert proc.returncode == 0, proc.stderr
    assert got == ["application/protobuf;vibscreen.CentroidBlock"] * 10


@pytest.mark.parametrize("args, says", [
    (["--encoding", "cbor"], "argument --encoding: invalid choice"),
    (["--encoding", "protobuf", "--accel", "corners"], "AccelBlocks (--accel) are json only"),
])
def test_bad_encoding_options_are_one_line(tmp_path, args, says):
    proc = subprocess.run([sys.executable, "-m", "monitor", "simulate", "--out", str(tmp_path / "x.mcap"), *args],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.mcap").exists()


def test_a_protobuf_recording_replays_to_the_alerts_of_the_same_data_in_json(tmp_path):
    scenarios = [Scenario(screen_id="r", duration_s=40, fault_group="D", fault_health=0.6, onset_s=10, seed=8, t0=T0)]
    results = {}
    for enc in ("json", "protobuf"):
        write_simulation(MODEL, scenarios, tmp_path / f"{enc}.mcap", encoding=enc)
        results[enc] = replay([tmp_path / f"{enc}.mcap"])
    j, p = results["json"], results["protobuf"]
    assert [(a.time, a.kind, a.level, a.location) for a in p.alerts] == \
        [(a.time, a.kind, a.level, a.location) for a in j.alerts] and p.alerts
    assert all(math.isclose(a.health, b.health, rel_tol=1e-6) for a, b in zip(p.alerts, j.alerts))
    _same_analysis([f.to_dict() for f in j.features], [f.to_dict() for f in p.features])
    assert p.summaries()[0]["state"] == "faulty" and p.summaries()[0]["location"] == "D"
