"""Learned baselines on disk: ``<dir>/<screen_id>.baseline.json`` (the daemon's ``--state-dir``).

Implements :class:`monitor.pipeline.stage.BaselineStore`; a save writes a
temporary file and renames it, so a crash never leaves half a baseline, and a
baseline it replaces (recommissioning) is kept as
``<screen_id>.baseline.replaced-<UTC time>.json``: nothing learned is ever lost.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..constants import valid_screen_id
from ..diagnosis.baseline import Baseline
from ..errors import MonitorError

__all__ = ["BaselineFiles"]


class BaselineFiles:
    """Learned baselines as ``<dir>/<screen_id>.baseline.json``; ``read_only``: saves change nothing (replay)."""

    def __init__(self, directory: str | Path, read_only: bool = False):
        self.dir, self.read_only = Path(directory), read_only
        if self.dir.exists() and not self.dir.is_dir():
            raise MonitorError(f"state dir {self.dir} is not a folder")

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
        if self.read_only:
            return
        self.dir.mkdir(parents=True, exist_ok=True)
        self.archive(screen_id)
        tmp = self._path(screen_id).with_suffix(".tmp")
        tmp.write_text(baseline.to_json())
        tmp.replace(self._path(screen_id))

    def archive(self, screen_id: str) -> Path | None:
        """Move the screen's baseline aside (it is no longer used); returns where, or None if none."""
        path = self._path(screen_id)
        if not path.exists():
            return None
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        for n in range(1000):
            dest = path.with_name(f"{screen_id}.baseline.replaced-{stamp}{f'-{n}' if n else ''}.json")
            if not dest.exists():
                path.rename(dest)
                return dest
        raise MonitorError(f"cannot archive the baseline of {screen_id}: too many replaced baselines in {self.dir}")
