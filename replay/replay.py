"""Offline replay: MCAP recordings through the daemon's own pipeline, as fast as the CPU allows.

Any recording works whose channels end in ``/centroid`` and carry CentroidBlocks
(JSON), whoever wrote it. Several files are one stream, in the order given
(rotated files of a daemon). The screen id comes from the topic
(``…/<id>/centroid``) and must match the payload's. Blocks the daemon rejected
were never recorded, and blocks rejected here change nothing, so replaying a
daemon's recording reproduces its features and alerts.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from monitor.config import MonitorConfig
from monitor.contract import Alert, CentroidBlock
from monitor.pipeline import Features, Pipeline
from monitor.recording import RecordingReader

CENTROID_SCHEMAS = {"", "vibscreen.CentroidBlock"}


@dataclass
class FileReport:
    path: Path
    blocks: int = 0
    complete: bool = True
    lost_bytes: int = 0
    error: str | None = None
    scenarios: list[dict] = field(default_factory=list)  # ground-truth metadata records


@dataclass
class ReplayResult:
    pipeline: Pipeline
    alerts: list[Alert] = field(default_factory=list)
    features: list[Features] = field(default_factory=list)
    files: list[FileReport] = field(default_factory=list)
    prefix: str = "screens"

    def summaries(self) -> list[dict]:
        return [self.pipeline.summary(sid) for sid in sorted(self.pipeline.screens)]

    def warnings(self) -> list[str]:
        out = []
        for f in self.files:
            if not f.complete:
                pct = 100 * f.lost_bytes / max(f.path.stat().st_size, 1)
                out.append(f"{f.path} was cut short ({f.error}): replayed its {f.blocks} blocks up to the last "
                           f"complete chunk; {f.lost_bytes} bytes ({pct:.1f} % of the file) could not be read")
        rej = self.pipeline.rejected
        if rej:
            out.append("rejected blocks: " + ", ".join(f"{k} {v}" for k, v in sorted(rej.items())))
        return out


def replay(paths: list[str | Path], config: MonitorConfig | None = None,
           on_block: Callable[[str, CentroidBlock, bytes], None] | None = None,
           on_outputs: Callable[[list], None] | None = None,
           progress: Callable[[int, int], None] | None = None) -> ReplayResult:
    """Run recordings through a fresh pipeline; outputs are collected and passed to ``on_outputs``."""
    result = ReplayResult(Pipeline(config))
    p = result.pipeline
    for path in paths:
        reader = RecordingReader(path)
        rep = FileReport(Path(path))
        result.files.append(rep)
        for i, msg in enumerate(reader):
            if not msg.topic.endswith("/centroid") or msg.schema not in CENTROID_SCHEMAS:
                continue
            parts = msg.topic.rsplit("/", 2)
            sid = parts[-2] if len(parts) == 3 else None
            if len(parts) == 3:
                result.prefix = parts[0]
            block, outputs = p.feed(msg.data, sid)
            if block is None:
                continue
            rep.blocks += 1
            if on_block is not None:
                on_block(msg.topic, block, msg.data)
            for o in outputs:
                (result.features if isinstance(o, Features) else result.alerts).append(o)
            if outputs and on_outputs is not None:
                on_outputs(outputs)
            if progress is not None and i % 200 == 0:
                progress(reader.bytes_used, reader.file_size)
        rep.complete, rep.lost_bytes, rep.error = reader.complete, reader.lost_bytes, reader.error
        rep.scenarios = [values for name, values in reader.metadata if name == "scenario"]
    return result


def progress_bar(label: str) -> Callable[[int, int], None]:
    """A one-line progress bar on standard error."""

    def show(done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        print(f"\r{label} [{bar:<30}] {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

    return show
