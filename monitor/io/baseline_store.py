"""Learned baselines on disk: ``<dir>/<screen_id>.baseline.json`` (the daemon's ``--state-dir``).

Implements :class:`monitor.pipeline.stage.BaselineStore`; a save writes a
temporary file and renames it, so a crash never leaves half a baseline.
"""

from __future__ import annotations

from pathlib import Path

from ..constants import valid_screen_id
from ..diagnosis.baseline import Baseline
from ..errors import MonitorError

__all__ = ["BaselineFiles"]


class BaselineFiles:
    """Learned baselines as ``<dir>/<screen_id>.baseline.json``."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)

    def _path(self, screen_id: str) -> Path:
        if not valid_screen_id(screen_id):
            raise MonitorError(f"invalid screen id {screen_id!r}")
        return self.dir / f"{screen_id}.baseline.json"

    def load(self, screen_id: str) -> Baseline | None:
        try:
            return Baseline.from_json(self._path(screen_id).read_text())
        except FileNotFoundError:
            return None
        except (ValueError, KeyError, TypeError) as exc:
            raise MonitorError(f"unreadable baseline for {screen_id}: {exc}") from exc

    def save(self, screen_id: str, baseline: Baseline) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self._path(screen_id).with_suffix(".tmp")
        tmp.write_text(baseline.to_json())
        tmp.replace(self._path(screen_id))
