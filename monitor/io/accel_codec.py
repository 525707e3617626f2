"""AccelBlock payloads (``../shared/contract.md``): decode and validate, encode.

>>> import numpy as np
>>> b = AccelBlock("s1", 0, 1765000000.0, 1000.0, ("fl", "fr", "dl"),
...                np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5]]), np.zeros((3, 3, 5)))
>>> c = parse_accel_block(encode_accel_block(b))
>>> c.names, c.n, c.positions[1].tolist()
(('fl', 'fr', 'dl'), 5, [2.2, 0.2, -1.5])
>>> parse_accel_block(b'{"screen_id": "s1", "seq": 0, "t0": 1765000000.0, "fs": 1000.0, "sensors": []}')
Traceback (most recent call last):
...
monitor.errors.InvalidBlock: bad_sensors: sensors must be a list of 1..16 objects
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..constants import MAX_POSITION_M, valid_screen_id
from ..errors import InvalidBlock
from ..records import AccelBlock
from .contract import MAX_SAMPLES, may_hold_bools, parse_header, sample_array

__all__ = ["parse_accel_block", "encode_accel_block", "MAX_SENSORS", "MAX_POSITION_M", "AXES"]

MAX_SENSORS = 16
AXES = ("ax", "ay", "az")


def parse_accel_block(payload: bytes | str) -> AccelBlock:
    """Decode and validate one AccelBlock; raises :class:`InvalidBlock` naming what is wrong."""
    obj, sid, seq, t0, fs = parse_header(payload)
    sensors = obj.get("sensors")
    if not isinstance(sensors, list) or not 1 <= len(sensors) <= MAX_SENSORS:
        raise InvalidBlock("bad_sensors", f"sensors must be a list of 1..{MAX_SENSORS} objects")
    names, positions, rows = [], [], []
    for i, s in enumerate(sensors):
        name, pos = _sensor(s, i)
        if name in names:
            raise InvalidBlock("bad_sensors", f"sensor name {name!r} is given twice")
        names.append(name)
        positions.append(pos)
        for ax in AXES:
            v = s.get(ax)
            if not isinstance(v, list) or not 1 <= len(v) <= MAX_SAMPLES:
                raise InvalidBlock("bad_length", f"sensor {name!r}: {ax} must be a list of 1..{MAX_SAMPLES} numbers")
            rows.append(v)
    if len({len(r) for r in rows}) != 1:
        raise InvalidBlock("bad_length", "the sensors' arrays differ in length")
    data = sample_array(rows, "m/s²", may_hold_bools(payload)).reshape(len(names), 3, -1)
    return AccelBlock(sid, seq, t0, fs, tuple(names), np.array(positions), data)


def _sensor(s: Any, i: int) -> tuple[str, list[float]]:
    if not isinstance(s, dict):
        raise InvalidBlock("bad_sensors", f"sensors[{i}] is not an object")
    name = s.get("name")
    if not valid_screen_id(name):
        raise InvalidBlock("bad_sensors", f"sensors[{i}]: name must be 1-64 of A-Z a-z 0-9 _ -")
    pos = s.get("position")
    if (not isinstance(pos, list) or len(pos) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= MAX_POSITION_M
            for v in pos)):
        raise InvalidBlock("bad_position", f"sensor {name!r}: position must be 3 numbers within "
                                           f"±{MAX_POSITION_M:g} m")
    return name, [float(v) for v in pos]


def encode_accel_block(b: AccelBlock) -> bytes:
    """UTF-8 JSON of an AccelBlock; samples with 7 significant digits."""
    sensors = []
    for name, pos, xyz in zip(b.names, b.positions, b.data):
        arrays = ", ".join(f'"{ax}": [' + ",".join(["%.7g" % v for v in row.tolist()]) + "]"
                           for ax, row in zip(AXES, xyz))
        sensors.append(f'{{"name": "{name}", "position": [{", ".join(repr(float(v)) for v in pos)}], {arrays}}}')
    return (f'{{"screen_id": "{b.screen_id}", "seq": {b.seq}, "t0": {b.t0!r}, "fs": {b.fs!r}, '
            f'"sensors": [{", ".join(sensors)}]}}').encode()
