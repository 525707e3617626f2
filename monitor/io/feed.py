"""Payloads into the pipeline: parse, check the key's screen id, update; rejections are counted.

>>> from monitor.pipeline import Pipeline
>>> p = Pipeline()
>>> feed(p, b"{not json"), p.rejected["bad_json"]
((None, []), 1)
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import InvalidBlock
from ..pipeline.core import Pipeline
from ..records import CentroidBlock, Output
from .contract import parse_block

__all__ = ["feed", "OnReject"]

OnReject = Callable[[str, CentroidBlock | None], None]  # (reason, the parsed block if it parsed)


def feed(pipeline: Pipeline, payload: bytes | str, key_screen: str | None = None,
         not_after: float | None = None,
         on_reject: OnReject | None = None) -> tuple[CentroidBlock | None, list[Output]]:
    """Parse and process one payload: (the accepted block or None, outputs).

    ``key_screen`` is the screen id of the key the payload came on; the payload must
    name the same. ``not_after``: a live monitor's limit on t0 (UNIX s; later is
    refused as ``future_t0``). An invalid payload is counted (``pipeline.rejected``)
    and logged, never raised; it changes nothing. ``on_reject(reason, block)`` hears
    of every refusal.
    """
    block = None
    try:
        block = parse_block(payload)
        if key_screen is not None and block.screen_id != key_screen:
            raise InvalidBlock("id_mismatch", f"payload says {block.screen_id!r}, key says {key_screen!r}")
        if not_after is not None and block.t0 > not_after:
            raise InvalidBlock("future_t0", f"t0 {block.t0:.3f} is after {not_after:.3f}, this monitor's "
                                            "clock plus its allowance")
        return block, pipeline.update(block)
    except InvalidBlock as exc:
        pipeline.reject(exc.reason, str(exc), key_screen)
        if on_reject is not None:
            on_reject(exc.reason, block)
        return None, []
