"""Helpers of the resilience tests: a small real disk to fill, status queries, recorded blocks."""

from __future__ import annotations

import errno
import json
import os
import subprocess
from pathlib import Path

import pytest

from monitor.io.contract import parse_block
from monitor.io.reader import RecordingReader


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs mounted for the test (skipped when mounting is not allowed here)."""
    d = tmp_path / "rec"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs to fill (needs root): {r.stderr.strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def fill(d: Path) -> Path:
    """Fill the file system of ``d`` to the last byte; returns the filler file."""
    path = d / "filler"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        while True:
            try:
                if os.write(fd, b"\0" * 4096) == 0:
                    break
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                break
    finally:
        os.close(fd)
    return path


def status(session, sid: str = "*", timeout: float = 5.0) -> list[dict]:
    """The status replies for ``screens/<sid>/status``."""
    return [json.loads(r.ok.payload.to_bytes()) for r in session.get(f"screens/{sid}/status", timeout=timeout)
            if r.ok is not None]


def blocks_of(files, sid: str) -> list[int]:
    """The seqs of the recorded CentroidBlocks of one screen, in file order."""
    return [parse_block(m.data).seq for f in files for m in RecordingReader(f)
            if m.topic == f"screens/{sid}/centroid"]
