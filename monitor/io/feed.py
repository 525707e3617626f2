"""Payloads into the pipeline: parse, check the key's screen id, update; rejections are counted.

>>> from monitor.pipeline import Pipeline
>>> p = Pipeline()
>>> feed(p, b"{not json"), p.rejected["bad_json"]
((None, []), 1)
"""

from __future__ import annotations

from ..errors import InvalidBlock
from ..pipeline.core import Pipeline
from ..records import CentroidBlock, Output
from .contract import parse_block

__all__ = ["feed"]


def feed(pipeline: Pipeline, payload: bytes | str,
         key_screen: str | None = None) -> tuple[CentroidBlock | None, list[Output]]:
    """Parse and process one payload: (the accepted block or None, outputs).

    ``key_screen`` is the screen id of the key the payload came on; the payload must
    name the same. An invalid payload is counted (``pipeline.rejected``) and logged,
    never raised; it changes nothing.
    """
    try:
        block = parse_block(payload)
        if key_screen is not None and block.screen_id != key_screen:
            raise InvalidBlock("id_mismatch", f"payload says {block.screen_id!r}, key says {key_screen!r}")
        return block, pipeline.update(block)
    except InvalidBlock as exc:
        pipeline.reject(exc.reason, str(exc), key_screen)
        return None, []
