"""CentroidBlocks in protobuf (``vibscreen.CentroidBlock``, ``vibscreen.proto`` beside this file).

The message's descriptor is built here at run time from the same definition as
``vibscreen.proto`` (a test compiles that file with protoc and compares), so no
generated code tied to one protobuf release is shipped. Samples are
``repeated float`` (packed float32: 7 significant digits, as the JSON encoder's
``%.7g``); seq, t0 and fs are ``optional`` so that a missing one is refused as in
JSON. :func:`parse_block_pb` applies the JSON parser's checks and reasons, plus
``bad_protobuf`` for bytes that are not the message.

>>> import numpy as np
>>> b = CentroidBlock("s1", 7, 1765000000.5, 1000.0, np.full((6, 3), 0.25))
>>> got = parse_block_pb(encode_block_pb(b))
>>> got.seq, got.t0, got.data.shape, float(got.data[5, 2])
(7, 1765000000.5, (6, 3), 0.25)
>>> parse_block_pb(b"\\xff\\xff")
Traceback (most recent call last):
...
monitor.errors.InvalidBlock: bad_protobuf: not a vibscreen.CentroidBlock message
"""

from __future__ import annotations

from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError

from ..constants import CHANNELS
from ..errors import InvalidBlock
from ..records import CentroidBlock
from .contract import check_header, check_lengths, check_size, sample_array

__all__ = ["parse_block_pb", "encode_block_pb", "MESSAGE_NAME", "FILE_DESCRIPTOR_SET", "file_descriptor",
           "CentroidBlockMessage"]

MESSAGE_NAME = "vibscreen.CentroidBlock"
_F = descriptor_pb2.FieldDescriptorProto
_HEADER = (("seq", _F.TYPE_UINT64), ("t0", _F.TYPE_DOUBLE), ("fs", _F.TYPE_DOUBLE))  # optional: presence kept


def file_descriptor() -> descriptor_pb2.FileDescriptorProto:
    """``vibscreen.proto`` as a descriptor (what protoc makes of it, less the json_name it adds)."""
    fd = descriptor_pb2.FileDescriptorProto(name="vibscreen.proto", package="vibscreen", syntax="proto3")
    msg = fd.message_type.add(name="CentroidBlock")
    msg.field.add(name="screen_id", number=1, label=_F.LABEL_OPTIONAL, type=_F.TYPE_STRING)
    for i, (name, kind) in enumerate(_HEADER):
        msg.field.add(name=name, number=2 + i, label=_F.LABEL_OPTIONAL, type=kind, oneof_index=i,
                      proto3_optional=True)
    for i, ch in enumerate(CHANNELS):
        msg.field.add(name=ch, number=5 + i, label=_F.LABEL_REPEATED, type=_F.TYPE_FLOAT)
    for name, _ in _HEADER:  # proto3 optional fields live in synthetic oneofs named _<field>
        msg.oneof_decl.add(name="_" + name)
    return fd


def _message_class() -> Any:
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file_descriptor())
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(MESSAGE_NAME))


CentroidBlockMessage: Any = _message_class()
FILE_DESCRIPTOR_SET: bytes = descriptor_pb2.FileDescriptorSet(file=[file_descriptor()]).SerializeToString()
"""The MCAP ``protobuf`` schema's data (a serialized FileDescriptorSet), as Foxglove reads it."""


def parse_block_pb(payload: bytes) -> CentroidBlock:
    """Decode and validate one protobuf CentroidBlock; raises :class:`InvalidBlock` (the JSON reasons)."""
    check_size(payload)
    try:
        m = CentroidBlockMessage.FromString(payload)
    except DecodeError:
        raise InvalidBlock("bad_protobuf", f"not a {MESSAGE_NAME} message") from None
    header = [getattr(m, name) if m.HasField(name) else None for name, _ in _HEADER]
    sid, seq, t0, fs = check_header(m.screen_id, *header)
    rows = [getattr(m, ch) for ch in CHANNELS]
    check_lengths(rows)
    return CentroidBlock(sid, seq, t0, fs, sample_array(rows, "m, rad"))


def encode_block_pb(b: CentroidBlock) -> bytes:
    """The protobuf bytes of a block (samples as float32)."""
    return CentroidBlockMessage(screen_id=b.screen_id, seq=b.seq, t0=b.t0, fs=b.fs,
                                **dict(zip(CHANNELS, b.data.tolist()))).SerializeToString()
