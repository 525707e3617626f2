"""Both kinds of sensor block on the wire: the key leaf each travels on, its encodings, encoding and decoding.

A block's encoding is named as MCAP names a channel's ``message_encoding``: ``json`` (the
contract's, the default) or ``protobuf`` (CentroidBlocks only: ``vibscreen.CentroidBlock``).
On Zenoh they are ``application/json`` and ``application/protobuf;vibscreen.CentroidBlock``.

>>> import numpy as np
>>> from monitor.records import CentroidBlock
>>> b = CentroidBlock("s1", 0, 1765000000.0, 1000.0, np.zeros((6, 2)))
>>> leaf_of(b), type(parse("centroid", encode(b))).__name__
('centroid', 'CentroidBlock')
>>> parse("centroid", encode(b, "protobuf"), "protobuf").n
2
>>> [encoding_of(z) for z in ("application/json", "application/protobuf;vibscreen.CentroidBlock", "zenoh/bytes")]
['json', 'protobuf', 'json']
"""

from __future__ import annotations

from ..errors import InvalidBlock, MonitorError
from ..records import AccelBlock, Block
from .accel_codec import encode_accel_block, parse_accel_block
from .contract import encode_block, parse_block
from .protobuf_codec import MESSAGE_NAME, encode_block_pb, parse_block_pb

__all__ = ["encode", "parse", "leaf_of", "encoding_of", "zenoh_encoding", "block_encoding", "LEAVES", "REJECTED", "ENCODINGS"]

LEAVES = ("centroid", "accel")  # <prefix>/<id>/<leaf>: the keys sensors publish on
REJECTED = {"centroid": "rejected", "accel": "rejected_accel"}  # where a daemon records out-of-order blocks
ENCODINGS = ("json", "protobuf")  # as MCAP message_encoding names them; json is the contract's
_PROTOBUF_MIME = "application/protobuf"


def leaf_of(b: Block) -> str:
    return "accel" if isinstance(b, AccelBlock) else "centroid"


def encoding_of(zenoh_encoding: str) -> str:
    """The block encoding of a Zenoh sample's encoding: ``protobuf`` for ``application/protobuf`` (with
    no schema or ``vibscreen.CentroidBlock``), that string itself for another protobuf schema (which
    :func:`parse` refuses), and ``json`` for everything else (the contract's, and senders that set none)."""
    mime, _, schema = zenoh_encoding.partition(";")
    if mime != _PROTOBUF_MIME:
        return "json"
    return "protobuf" if schema in ("", MESSAGE_NAME) else zenoh_encoding


def block_encoding(message_encoding: str) -> str:
    """An MCAP channel's message encoding as a block encoding: ``protobuf``, else the contract's ``json``
    (foreign writers may leave it empty)."""
    return "protobuf" if message_encoding == "protobuf" else "json"


def zenoh_encoding(encoding: str) -> str:
    """The Zenoh encoding to publish a block of ``encoding`` with."""
    return f"{_PROTOBUF_MIME};{MESSAGE_NAME}" if encoding == "protobuf" else "application/json"


def encode(b: Block, encoding: str = "json") -> bytes:
    """The payload of either kind of block: UTF-8 JSON, or protobuf (CentroidBlocks only)."""
    if encoding == "json":
        return encode_accel_block(b) if isinstance(b, AccelBlock) else encode_block(b)
    if encoding == "protobuf" and not isinstance(b, AccelBlock):
        return encode_block_pb(b)
    raise MonitorError(f"encoding {encoding!r}: CentroidBlocks are json or protobuf, AccelBlocks json only")


def parse(leaf: str, payload: bytes | str, encoding: str = "json") -> Block:
    """Decode and validate a payload of key leaf ``leaf`` (``centroid``/``rejected`` or
    ``accel``/``rejected_accel``) in ``encoding``; raises :class:`~monitor.errors.InvalidBlock`."""
    accel = leaf in ("accel", "rejected_accel")
    if encoding == "json":
        return parse_accel_block(payload) if accel else parse_block(payload)
    if encoding == "protobuf" and not accel and isinstance(payload, bytes):
        return parse_block_pb(payload)
    kinds = "AccelBlocks (json only)" if accel else "CentroidBlocks (json, protobuf)"
    raise InvalidBlock("bad_encoding", f"{encoding[:80]!r} is not an encoding of {kinds}")
