"""``python -m monitor simulate``: the simulated sensor, to an MCAP file or live over Zenoh."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.codec import encode, leaf_of
from ..io.contract import DEFAULT_PREFIX, key
from ..io.recorder import Recorder
from ..physics.model import ScreenModel
from ..physics.scenario import Scenario
from ..physics.simulator import simulate_fleet

if TYPE_CHECKING:
    import zenoh

    from ..live.publisher import Delivery

__all__ = ["write_simulation", "publish_live"]


def write_simulation(model: ScreenModel, scenarios: Sequence[Scenario], out: Path,
                     prefix: str = DEFAULT_PREFIX) -> int:
    """Simulate as fast as possible into one MCAP file; returns the number of blocks."""
    n = 0
    with Recorder(out, atomic=True) as rec:  # a crash never leaves a half file under the name
        for sc in scenarios:
            rec.metadata("scenario", sc.metadata())
        for b in simulate_fleet(model, list(scenarios)):
            rec.write(key(prefix, b.screen_id, leaf_of(b)), b.t0, encode(b), sequence=b.seq)
            n += 1
    return n


def publish_live(conf: zenoh.Config, model: ScreenModel, scenarios: Sequence[Scenario],
                 prefix: str = DEFAULT_PREFIX, speed: float = 1.0) -> Delivery:
    """Stream the scenarios over a Zenoh session of ``conf``, paced; returns the blocks published."""
    from ..live.publisher import stream
    from ..live.transport import open_session

    with open_session(conf) as session:
        return stream(session, model, scenarios, prefix, speed)
