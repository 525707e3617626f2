"""Checks of the files and folders a command reads and writes, and writing a file atomically.

Each raises :class:`~monitor.errors.MonitorError` with one line naming the option and what is wrong,
before anything is written.

>>> check_inputs(["a.mcap", "b.mcap"])
[PosixPath('a.mcap'), PosixPath('b.mcap')]
>>> check_inputs(["a.mcap", "./a.mcap"])
Traceback (most recent call last):
...
monitor.errors.MonitorError: files: ./a.mcap is given twice (same file as a.mcap)
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from ..errors import MonitorError
from ..user_files import check_regular_file

__all__ = ["recording_paths", "check_output", "check_inputs", "check_folder", "write_atomic"]


def check_inputs(paths: Iterable[str | Path], option: str = "files", exist: bool = False) -> list[Path]:
    """Refuse a file given twice (compared by resolved path); ``exist``: also one that is missing, a folder or
    not a regular file (a FIFO would wait for a writer)."""
    seen: dict[Path, str] = {}
    for p in paths:
        if exist:
            check_regular_file(p, str(p))
        r = Path(p).resolve()
        if r in seen:
            raise MonitorError(f"{option}: {p} is given twice (same file as {seen[r]})")
        seen[r] = str(p)
    return [Path(p) for p in paths]


def recording_paths(args: Iterable[str | Path], option: str = "files") -> list[Path]:
    """MCAP files, a folder expanded to the ``*.mcap`` in it by name (a daemon's files: in time order), each
    checked as :func:`check_inputs` does with ``exist``; a folder without one is refused."""
    out = []
    for arg in args:
        p = Path(arg)
        if not p.is_dir():
            out.append(p)
            continue
        found = sorted(p.glob("*.mcap"))
        if not found:
            raise MonitorError(f"{option}: the folder {arg} holds no .mcap file")
        out += found
    return check_inputs(out, option, exist=True)


def check_output(path: str | Path, option: str, inputs: Iterable[str | Path] = (), force: bool = False,
                 force_flag: str = "--force") -> Path:
    """Refuse an output that is one of the inputs (always) or an existing file (unless ``force``)."""
    out = Path(path)
    resolved = out.resolve()
    for p in inputs:
        if Path(p).resolve() == resolved or (Path(p).is_dir() and resolved.parent == Path(p).resolve()
                                             and out.suffix == ".mcap"):
            raise MonitorError(f"{option} {path} is one of the inputs; choose another path")
    if out.is_dir():
        raise MonitorError(f"{option} {path} is a folder")
    if out.exists() and not force:
        raise MonitorError(f"{option} {path} exists; use {force_flag} to overwrite it")
    return out


def check_folder(path: str | Path, option: str) -> Path:
    """A folder the command will write into: refused if a file or not writable; a missing one must be
    creatable (its nearest existing parent writable). Nothing is created here: a start that fails
    later leaves nothing behind."""
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise MonitorError(f"{option} {path} is a file, not a folder")
    probe = d
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise MonitorError(f"{option} {path}: cannot create the folder ({probe} is a file)")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise MonitorError(f"{option} {path}: {'the folder' if probe == d else probe} is not writable")
    return d


def write_atomic(path: str | Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``.

    A crash or an error leaves ``path`` as it was (the temporary file is removed).
    """
    final = Path(path)
    tmp = final.with_name(f".{final.stem}.{os.getpid()}.part{final.suffix}")
    try:
        write(tmp)
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
