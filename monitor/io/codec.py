"""Both kinds of sensor block on the wire: the key leaf each travels on, its encoding and decoding.

>>> import numpy as np
>>> from monitor.records import CentroidBlock
>>> b = CentroidBlock("s1", 0, 1765000000.0, 1000.0, np.zeros((6, 2)))
>>> leaf_of(b), type(parse("centroid", encode(b))).__name__
('centroid', 'CentroidBlock')
"""

from __future__ import annotations

from ..records import AccelBlock, Block
from .accel_codec import encode_accel_block, parse_accel_block
from .contract import encode_block, parse_block

__all__ = ["encode", "parse", "leaf_of", "LEAVES", "REJECTED"]

LEAVES = ("centroid", "accel")  # <prefix>/<id>/<leaf>: the keys sensors publish on
REJECTED = {"centroid": "rejected", "accel": "rejected_accel"}  # where a daemon records out-of-order blocks


def leaf_of(b: Block) -> str:
    return "accel" if isinstance(b, AccelBlock) else "centroid"


def encode(b: Block) -> bytes:
    """UTF-8 JSON of either kind of block."""
    return encode_accel_block(b) if isinstance(b, AccelBlock) else encode_block(b)


def parse(leaf: str, payload: bytes | str) -> Block:
    """Decode and validate a payload of key leaf ``leaf`` (``centroid``/``rejected`` or
    ``accel``/``rejected_accel``); raises :class:`~monitor.errors.InvalidBlock`."""
    return parse_accel_block(payload) if leaf in ("accel", "rejected_accel") else parse_block(payload)
