"""Payloads into the pipeline: parse, check the key's screen id, update; rejections are counted.

>>> from monitor.pipeline import Pipeline
>>> p = Pipeline()
>>> feed(p, b"{not json"), p.rejected["bad_json"]
((None, []), 1)
"""

from __future__ import annotations

from collections.abc import Callable

from ..constants import MONITOR_ID, OWN_ID_REFUSED
from ..errors import InvalidBlock
from ..pipeline.core import Pipeline
from ..records import Block, CentroidBlock, Output
from .codec import parse

__all__ = ["feed", "check_block", "analysed", "OnReject"]

OnReject = Callable[[str, Block | None], None]  # (reason, the parsed block if it parsed)


def feed(pipeline: Pipeline, payload: bytes | str, key_screen: str | None = None,
         not_after: float | None = None, on_reject: OnReject | None = None,
         leaf: str = "centroid", encoding: str = "json") -> tuple[Block | None, list[Output]]:
    """Parse and process one payload that came on a key ending in ``leaf`` (``centroid``,
    ``accel``, or a daemon's ``rejected``/``rejected_accel``) in ``encoding`` (``json`` or
    ``protobuf``: :mod:`monitor.io.codec`): (the accepted block or None, outputs).

    ``key_screen`` is the screen id of the key the payload came on; the payload must
    name the same. ``not_after``: a live monitor's limit on t0 (UNIX s; later is
    refused as ``future_t0``). An invalid payload is counted (``pipeline.rejected``)
    and logged, never raised; it changes nothing. ``on_reject(reason, block)`` hears
    of every refusal.
    """
    block = None
    try:
        block = parse(leaf, payload, encoding)
        check_block(block, key_screen, not_after)
        return block, pipeline.update(block)
    except InvalidBlock as exc:
        pipeline.reject(exc.reason, str(exc), key_screen)
        if on_reject is not None:
            on_reject(exc.reason, block)
        return None, []


def check_block(block: Block, key_screen: str | None = None, not_after: float | None = None) -> None:
    """Refuse (``InvalidBlock``) a parsed block that names another screen than its key's, or starts
    after ``not_after`` (what :func:`feed` checks before the pipeline), or whose key or payload names the
    monitor's own id."""
    if MONITOR_ID in (block.screen_id, key_screen):
        raise InvalidBlock("bad_screen_id", OWN_ID_REFUSED)
    if key_screen is not None and block.screen_id != key_screen:
        raise InvalidBlock("id_mismatch", f"payload says {block.screen_id!r}, key says {key_screen!r}")
    if not_after is not None and block.t0 > not_after:
        raise InvalidBlock("future_t0", f"t0 {block.t0:.3f} is after {not_after:.3f}, this monitor's "
                                        "clock plus its allowance")


def analysed(pipeline: Pipeline, block: Block) -> CentroidBlock | None:
    """The centroid motion an accepted block was analysed as: the block itself, or an AccelBlock's
    fusion (None while its good sensors cannot observe the six motions)."""
    return block if isinstance(block, CentroidBlock) else pipeline.fused(block.screen_id)
