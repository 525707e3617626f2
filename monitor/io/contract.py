"""The external contract (``../shared/contract.md``): keys, CentroidBlock payloads and their limits.

>>> import numpy as np
>>> b = CentroidBlock("s1", 0, 1765000000.0, 1000.0, np.zeros((6, 3)))
>>> parse_block(encode_block(b)).n
3
>>> parse_block(b'{"screen_id": "s 1"}')
Traceback (most recent call last):
...
monitor.errors.InvalidBlock: bad_screen_id: screen_id must be 1-64 of A-Z a-z 0-9 _ -
"""

from __future__ import annotations

from collections.abc import Sequence, Sized
from itertools import chain
from typing import Any, TypeGuard

import numpy as np
import orjson

from ..constants import CHANNELS, LEVELS, SCREEN_ID, valid_screen_id
from ..errors import InvalidBlock, MonitorError
from ..records import CentroidBlock

__all__ = ["parse_block", "encode_block", "encode_block_f32", "key", "screen_of_key", "valid_screen_id", "InvalidBlock",
           "CentroidBlock", "SCREEN_ID", "MAX_SAMPLES", "FS_RANGE", "DEFAULT_PREFIX", "LEVELS", "T0_RANGE",
           "MAX_SEQ", "MAX_PAYLOAD_BYTES", "MAX_ABS_SAMPLE", "parse_header", "check_header", "check_lengths",
           "check_size", "sample_array", "may_hold_bools"]

MAX_SAMPLES = 10_000
T0_RANGE = (946684800.0, 4102444800.0)  # UNIX s: 2000-01-01 .. 2100-01-01, the contract's range
MAX_SEQ = 2**63  # seq < this
MAX_PAYLOAD_BYTES = 16 << 20  # the contract's largest AccelBlock (16 sensors x 3 x 10,000 samples) is about
# 9 MB of JSON with every double in full (a CentroidBlock's under 2 MB); larger is never decoded
MAX_ABS_SAMPLE = 1e6  # m or rad: beyond, no screen's motion (and squares would overflow downstream)
FS_RANGE = (50.0, 100_000.0)  # Hz: below 50 Hz a 16 Hz screen cannot be analysed
DEFAULT_PREFIX = "screens"


def key(prefix: str, screen_id: str, leaf: str) -> str:
    """``<prefix>/<id>/<leaf>``; refuses an id that is not in the contract's alphabet."""
    if not valid_screen_id(screen_id):
        raise MonitorError(f"invalid screen id {screen_id!r}")
    return f"{prefix}/{screen_id}/{leaf}"


def screen_of_key(prefix: str, k: str, leaf: str) -> str | None:
    """The screen id in ``<prefix>/<id>/<leaf>``, or None when ``k`` is not such a key."""
    head, sep, rest = k.partition(prefix + "/")
    if head or not sep or not rest.endswith("/" + leaf):
        return None
    sid = rest[: -len(leaf) - 1]
    return sid if valid_screen_id(sid) else None


def parse_block(payload: bytes | str) -> CentroidBlock:
    """Decode and validate one CentroidBlock; raises :class:`InvalidBlock`."""
    obj, sid, seq, t0, fs = parse_header(payload)
    rows = [obj.get(ch) for ch in CHANNELS]
    check_lengths([r if isinstance(r, list) else None for r in rows])
    return CentroidBlock(sid, seq, t0, fs, sample_array(rows, "m, rad", may_hold_bools(payload)))


def check_lengths(rows: Sequence[Sized | None]) -> None:
    """The six channels (None: missing or not an array) each of 1..MAX_SAMPLES samples, all of one length."""
    for ch, v in zip(CHANNELS, rows):
        if v is None or not 1 <= len(v) <= MAX_SAMPLES:
            raise InvalidBlock("bad_length", f"{ch} must be a list of 1..{MAX_SAMPLES} numbers")
    if len({len(r) for r in rows if r is not None}) != 1:
        raise InvalidBlock("bad_length", "the six arrays differ in length")


def parse_header(payload: bytes | str) -> tuple[dict[str, Any], str, int, float, float]:
    """Decode a block's JSON and check the fields every block has: (object, screen_id, seq, t0, fs)."""
    check_size(payload)
    try:
        obj = orjson.loads(payload)  # 5x the standard library's speed; strict JSON (no NaN literals)
    except orjson.JSONDecodeError as exc:
        raise InvalidBlock("bad_json", str(exc)[:80]) from None
    if not isinstance(obj, dict):
        raise InvalidBlock("bad_json", "not a JSON object")
    sid, seq, t0, fs = check_header(obj.get("screen_id"), obj.get("seq"), obj.get("t0"), obj.get("fs"))
    return obj, sid, seq, t0, fs


def check_size(payload: bytes | str) -> None:
    """A payload over MAX_PAYLOAD_BYTES is never decoded."""
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise InvalidBlock("too_large", f"{len(payload)} bytes, over the {MAX_PAYLOAD_BYTES >> 20} MB limit")


def check_header(sid: object, seq: object, t0: object, fs: object) -> tuple[str, int, float, float]:
    """The fields every block has, checked whatever its encoding: (screen_id, seq, t0, fs)."""
    if not valid_screen_id(sid):
        raise InvalidBlock("bad_screen_id", "screen_id must be 1-64 of A-Z a-z 0-9 _ -")
    if not isinstance(seq, int) or isinstance(seq, bool) or not 0 <= seq < MAX_SEQ:
        raise InvalidBlock("bad_seq", f"seq must be an integer in 0..2^63-1, got {str(seq)[:40]}")
    if not _is_number(t0) or not T0_RANGE[0] <= t0 <= T0_RANGE[1]:  # NaN fails too
        raise InvalidBlock("bad_t0", f"t0 must be a UNIX time in {T0_RANGE[0]:.0f}..{T0_RANGE[1]:.0f}, "
                                     f"got {str(t0)[:40]}")
    if not _is_number(fs) or not FS_RANGE[0] <= fs <= FS_RANGE[1]:
        raise InvalidBlock("bad_fs", f"fs must be in {FS_RANGE[0]:g}..{FS_RANGE[1]:g} Hz, got {fs!r}")
    return sid, seq, float(t0), float(fs)


def sample_array(rows: list[Any], units: str, bools: bool = False) -> np.ndarray:
    """Equal-length lists of samples as a float array; refuses non-numbers (strings such as ``"0.5"`` too),
    non-finite and huge values. ``bools``: the rows may hold JSON ``true``/``false`` (refused one by one; numpy
    would take them as 1 and 0 beside numbers), which :func:`may_hold_bools` tells from the payload.

    >>> sample_array([[0, 1.5], [2, 3]], "m").dtype
    dtype('float64')
    >>> sample_array([[0.1, "0.5"]], "m")
    Traceback (most recent call last):
    ...
    monitor.errors.InvalidBlock: bad_value: arrays must hold numbers only
    >>> sample_array([[None, "0.5"]], "m")
    Traceback (most recent call last):
    ...
    monitor.errors.InvalidBlock: bad_value: arrays must hold numbers only
    >>> sample_array([[0.1, True]], "m", bools=True)
    Traceback (most recent call last):
    ...
    monitor.errors.InvalidBlock: bad_value: arrays must hold numbers only
    """
    try:
        data = np.array(rows)
        if data.dtype.kind == "O":  # a null among numbers: NaN, below (a string beside it is no number)
            if any(isinstance(v, str) for v in chain.from_iterable(r if isinstance(r, list) else [r] for r in rows)):
                raise ValueError("a string")
            data = np.array(rows, dtype=float)
    except (TypeError, ValueError):  # nested lists, objects, a string beside a null
        raise InvalidBlock("bad_value", "arrays must hold numbers only") from None
    if data.dtype.kind not in "fiu" or data.ndim != 2 or (bools and bool in set(map(type, chain(*rows)))):
        raise InvalidBlock("bad_value", "arrays must hold numbers only")
    data = data.astype(float, copy=False)
    if not np.max(np.abs(data)) <= MAX_ABS_SAMPLE:  # one pass on every block; NaN and ±inf fail it too
        if not np.all(np.isfinite(data)):
            raise InvalidBlock("non_finite", "arrays must hold finite numbers")
        raise InvalidBlock("bad_value", f"samples must be within ±{MAX_ABS_SAMPLE:g} ({units})")
    return data


def may_hold_bools(payload: bytes | str) -> bool:
    """Whether a JSON payload may hold a ``true`` or ``false`` (a quick look at its text, for :func:`sample_array`).

    >>> may_hold_bools(b'{"x": [0.1, 0.2]}'), may_hold_bools('{"x": [0.1, false]}')
    (False, True)
    """
    t, f = ("true", "false") if isinstance(payload, str) else (b"true", b"false")
    return t in payload or f in payload  # type: ignore[operator]


def _is_number(v: object) -> TypeGuard[int | float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def encode_block(b: CentroidBlock) -> bytes:
    """UTF-8 JSON of a block; samples with 7 significant digits (≪ sensor noise)."""
    parts = [f'{{"screen_id": "{b.screen_id}", "seq": {b.seq}, "t0": {b.t0!r}, "fs": {b.fs!r}']
    for ch, row in zip(CHANNELS, b.data):
        parts.append(f'"{ch}": [' + ",".join(["%.7g" % v for v in row.tolist()]) + "]")
    return (", ".join(parts) + "}").encode()


def encode_block_f32(b: CentroidBlock) -> bytes:
    """UTF-8 JSON of a block, its samples rounded to float32 (each the shortest decimal naming that float32: up
    to 9 significant digits), by orjson: about 7× faster than :func:`encode_block`. For what the monitor writes
    of its own and never analyses again, an accelerometer screen's fusion (``/fused``): encoding it was an
    eighth of the daemon's work on such a screen.

    >>> import numpy as np
    >>> b = CentroidBlock("s1", 7, 1765000000.5, 1000.0, np.full((6, 2), 0.1))
    >>> encode_block_f32(b)[:62]
    b'{"screen_id":"s1","seq":7,"t0":1765000000.5,"fs":1000.0,"x":[0'
    >>> got = parse_block(encode_block_f32(b))
    >>> bool(np.float32(got.data[5, 1]) == np.float32(0.1)), float(got.data[5, 1]), got.seq
    (True, 0.1, 7)
    """
    rows = dict(zip(CHANNELS, b.data.astype(np.float32)))
    return orjson.dumps({"screen_id": b.screen_id, "seq": b.seq, "t0": b.t0, "fs": b.fs, **rows},
                        option=orjson.OPT_SERIALIZE_NUMPY)
