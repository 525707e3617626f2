"""Learned baselines on disk: ``<dir>/<screen_id>.baseline.json`` (the daemon's ``--state-dir``).

Implements :class:`monitor.pipeline.stage.BaselineStore`; a save writes a
temporary file, syncs it to disk and renames it, so a crash or a power cut never leaves half a baseline, and a
baseline it replaces (recommissioning) is kept as
``<screen_id>.baseline.replaced-<UTC time>.json``: nothing learned is ever lost. A baseline that cannot be
read (damaged, empty) costs only its screen: it is logged in one line and moved aside as
``<screen_id>.baseline.unreadable-<UTC time>.json`` (left in place when ``read_only``), and the screen
commissions afresh as one never seen. A file that cannot be opened or read at all (too many open files, an
I/O error, no permission) is left as it is: the ``OSError`` goes to the caller, which tries again later.

>>> import tempfile
>>> d = Path(tempfile.mkdtemp())
>>> _ = (d / "s1.baseline.json").write_text("")  # a power cut before the fix
>>> BaselineFiles(d).load("s1"), sorted(p.name[:23] for p in d.iterdir())
(None, ['s1.baseline.unreadable-'])
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from ..constants import valid_screen_id
from ..diagnosis.baseline import Baseline
from ..errors import MonitorError

__all__ = ["BaselineFiles"]

log = logging.getLogger("monitor.baselines")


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
        """The screen's baseline; None when it has none, or one whose content cannot be read (see the module);
        ``OSError`` when the file cannot be read at all."""
        path = self._path(screen_id)
        try:
            text = path.read_text()
        except FileNotFoundError:
            return None
        try:
            return Baseline.from_json(text)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            aside = None if self.read_only else self._move_aside(path, screen_id, "unreadable")
            log.error("%s: unreadable baseline %s (%s: %s); %s", screen_id, path, type(exc).__name__,
                      str(exc)[:80], f"moved to {aside.name}, commissioning afresh" if aside else "not used")
            return None

    def save(self, screen_id: str, baseline: Baseline) -> None:
        if self.read_only:
            return
        self.dir.mkdir(parents=True, exist_ok=True)
        self.archive(screen_id)
        tmp = self._path(screen_id).with_suffix(".tmp")
        with open(tmp, "w") as f:
            f.write(baseline.to_json())
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(self._path(screen_id))

    def archive(self, screen_id: str) -> Path | None:
        """Move the screen's baseline aside (it is no longer used); returns where, or None if none."""
        path = self._path(screen_id)
        if not path.exists():
            return None
        dest = self._move_aside(path, screen_id, "replaced")
        if dest is None:
            raise MonitorError(f"cannot archive the baseline of {screen_id} in {self.dir}")
        return dest

    @staticmethod
    def _move_aside(path: Path, screen_id: str, why: str) -> Path | None:
        """Rename ``path`` to ``<screen_id>.baseline.<why>-<UTC time>[-n].json``; None if that cannot be done."""
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        for n in range(1000):
            dest = path.with_name(f"{screen_id}.baseline.{why}-{stamp}{f'-{n}' if n else ''}.json")
            if not dest.exists():
                try:
                    path.rename(dest)
                except OSError:
                    return None
                return dest
        return None
