"""Why protobuf with ``repeated float``: decode cost into numpy of one 100-sample CentroidBlock, by format.

    PYTHONPATH=. python tools/encoding_costs.py     # flatbuffers rows need `pip install flatbuffers`

A development measurement behind the README's choice (section "Encodings"); the monitor itself
uses only the first two rows' code (``monitor.io.codec.parse``). The other rows decode only, without
the validation the first two include, so they are lower bounds for those formats.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from monitor.constants import CHANNELS
from monitor.io.codec import encode, parse
from monitor.io.protobuf_codec import CentroidBlockMessage, file_descriptor
from monitor.physics.model import ScreenModel
from monitor.physics.scenario import Scenario
from monitor.physics.simulator import simulate

F = descriptor_pb2.FieldDescriptorProto


def variant(package: str, kind: int) -> type:
    """vibscreen.proto with the sample fields of another type (double; bytes of little-endian float32)."""
    fd = file_descriptor()
    fd.name, fd.package = f"{package}.proto", package
    for field in fd.message_type[0].field[4:]:
        field.type, field.label = kind, (F.LABEL_REPEATED if kind != F.TYPE_BYTES else F.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{package}.CentroidBlock"))


def flatbuffers_case(data: np.ndarray) -> tuple[bytes, Callable[[bytes], np.ndarray]] | None:
    """A FlatBuffers table of the same fields (float32 vectors), read with GetVectorAsNumpy."""
    try:
        import flatbuffers
        from flatbuffers import number_types
        from flatbuffers.table import Table
    except ImportError:
        return None
    b = flatbuffers.Builder(4096)
    vectors = [b.CreateNumpyVector(row.astype(np.float32)) for row in data]
    b.StartObject(4 + len(vectors))
    for i, v in enumerate(vectors):
        b.PrependUOffsetTRelativeSlot(4 + i, v, 0)
    b.Finish(b.EndObject())
    payload = bytes(b.Output())

    def decode(buf: bytes) -> np.ndarray:
        t = Table(buf, flatbuffers.encode.Get(number_types.UOffsetTFlags.packer_type, buf, 0))
        return np.array([t.GetVectorAsNumpy(number_types.Float32Flags, t.Offset(4 + 2 * (4 + i)))
                         for i in range(len(CHANNELS))], dtype=float)

    return payload, decode


def cases() -> dict[str, tuple[bytes, Callable[[bytes], object]]]:
    block = next(iter(simulate(ScreenModel(), Scenario(duration_s=0.1, t0=1765000000.0))))
    rows = dict(zip(CHANNELS, block.data.tolist()))
    head = {"screen_id": block.screen_id, "seq": block.seq, "t0": block.t0, "fs": block.fs}
    double, raw = variant("f64", F.TYPE_DOUBLE), variant("raw", F.TYPE_BYTES)
    raw_payload = raw(**head, **{c: r.astype("<f4").tobytes() for c, r in zip(CHANNELS, block.data)}).SerializeToString()
    out: dict[str, tuple[bytes, Callable[[bytes], object]]] = {
        "json (orjson), monitor's parse": (encode(block), lambda p: parse("centroid", p)),
        "protobuf repeated float, monitor's parse": (encode(block, "protobuf"),
                                                     lambda p: parse("centroid", p, "protobuf")),
        "protobuf repeated float, np.array": (encode(block, "protobuf"), lambda p: np.array(
            [getattr(m, c) for m in [CentroidBlockMessage.FromString(p)] for c in CHANNELS], dtype=float)),
        "protobuf repeated double, np.array": (double(**head, **rows).SerializeToString(), lambda p: np.array(
            [getattr(m, c) for m in [double.FromString(p)] for c in CHANNELS], dtype=float)),
        "protobuf repeated float, via list()": (encode(block, "protobuf"), lambda p: np.array(
            [list(getattr(m, c)) for m in [CentroidBlockMessage.FromString(p)] for c in CHANNELS], dtype=float)),
        "protobuf bytes + np.frombuffer (no plots)": (raw_payload, lambda p: np.array(
            [np.frombuffer(getattr(m, c), "<f4") for m in [raw.FromString(p)] for c in CHANNELS], dtype=float)),
    }
    fb = flatbuffers_case(block.data)
    if fb is not None:
        out["flatbuffers float32, GetVectorAsNumpy"] = fb
    return out


def main(repeats: int = 5000) -> None:
    for name, (payload, decode) in cases().items():
        decode(payload)
        t = time.perf_counter()
        for _ in range(repeats):
            decode(payload)
        print(f"{name:44} {len(payload):6d} bytes {1e6 * (time.perf_counter() - t) / repeats:7.1f} us")


if __name__ == "__main__":
    main()
