"""``python -m replay commission FILE.mcap… --state-dir DIR``: commissioning built from a healthy recording.

The recording runs through the pipeline with ``baseline = "learn"`` from a blank
slate (nothing stored is loaded); each screen that commissions gets its learned
baseline saved in ``DIR`` as the daemon and replay load it (``--state-dir``), an
earlier one there kept aside, never overwritten. A screen whose commissioning is
refused (it looked faulty, or did not run steadily for ``commissioning_s``) is
reported with the reason, and nothing is saved for it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from monitor.constants import BaselineSource
from monitor.io.baseline_store import BaselineFiles
from monitor.io.replay import replay
from monitor.pipeline.config import MonitorConfig

__all__ = ["Commissioned", "commission"]


@dataclass(frozen=True)
class Commissioned:
    screen_id: str
    ok: bool
    message: str  # what was learned, or why not
    path: Path | None = None  # where the baseline was saved


def commission(paths: Sequence[str | Path], state_dir: str | Path, config: MonitorConfig | None = None,
               screens: Sequence[str] | None = None,
               progress: Callable[[int, int, str], None] | None = None) -> tuple[list[Commissioned], list[str]]:
    """Commission every screen of ``paths`` (or only ``screens``); save what was learned in ``state_dir``.
    Returns each screen's outcome and what of the files could not be read (a file that is not MCAP skipped, one
    cut short or damaged)."""
    cfg = config or MonitorConfig()
    cfg = replace(cfg, pipeline=replace(cfg.pipeline, baseline="learn"))
    result = replay(list(paths), cfg, progress=progress)
    store = BaselineFiles(state_dir)
    out = []
    wanted = list(screens) if screens else list(result.pipeline.screen_ids)
    for sid in wanted:
        if sid not in result.pipeline:
            out.append(Commissioned(sid, False, "not in the recording"))
            continue
        snap = result.pipeline.snapshot(sid)
        b = snap.baseline
        if b.source != BaselineSource.LEARNED:
            why = snap.learning_aborted or (f"only {snap.latest.commissioning if snap.latest else 'no steady running'}"
                                            f"; commissioning needs {cfg.pipeline.commissioning_s:g} s")
            out.append(Commissioned(sid, False, f"refused: {why}"))
            continue
        store.save(sid, b)
        out.append(Commissioned(sid, True, f"commissioned from {b.learned_from_s:.0f} s of steady running; "
                                           f"{100 * (b.deviation or 0.0):.2f} % of its motion differs from the "
                                           f"drawing's", store.dir / f"{sid}.baseline.json"))
    return out, result.file_warnings()
