"""One progress line for every long command (simulate --out, evaluate, replay, tune, commission).

Drawn on standard error, and only when it is a terminal: :func:`terminal_progress`
gives ``None`` otherwise, so a pipe or a log file never holds a bar. The line
names what is being worked on (a file name, say), shows a bar, the percentage
and, once something is done, an estimate of the time left; it is redrawn at
most every ``every_s`` seconds, and ends with a newline when the work is done.

>>> import io
>>> ticks = iter([0.0, 1.0, 4.0])  # the clock at start, then at each call
>>> out = io.StringIO()
>>> p = Progress("replay", out, clock=lambda: next(ticks))
>>> p(1, 4, "a.mcap"); p(4, 4, "a.mcap")
>>> print(out.getvalue().replace("\\r", "|").replace(ERASE, ""))
|replay a.mcap [#######                     ]  25.0 %, 3 s left|replay a.mcap [############################] 100.0 %, took 4 s
<BLANKLINE>
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "terminal_progress", "format_seconds"]

WIDTH = 28  # characters of the bar
ERASE = "\x1b[K"  # erase to the end of the line: a shorter line leaves nothing of the longer one


def format_seconds(s: float) -> str:
    """``42 s``, ``3 min 20 s``, ``1 h 05 min``.

    >>> format_seconds(41.6), format_seconds(200), format_seconds(3900)
    ('42 s', '3 min 20 s', '1 h 05 min')
    """
    s = round(s)
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Callable as ``progress(done, total, item="")``, the shape every long command reports in."""

    def __init__(self, label: str, stream: TextIO | None = None, every_s: float = 0.1,
                 clock: Callable[[], float] = time.monotonic):
        self.label, self.stream, self.every_s, self.clock = label, stream or sys.stderr, every_s, clock
        self.started = clock()
        self._last = -float("inf")
        self._ended = False

    def __call__(self, done: float, total: float, item: str = "") -> None:
        now = self.clock()
        frac = min(max(done / total, 0.0), 1.0) if total > 0 else 1.0
        if self._ended or (frac < 1 and now - self._last < self.every_s):
            return
        self._last = now
        spent = now - self.started
        if frac >= 1:
            tail = f", took {format_seconds(spent)}"
        elif frac > 0:
            tail = f", {format_seconds(spent * (1 - frac) / frac)} left"
        else:
            tail = ""
        name = f"{self.label} {item}" if item else self.label
        bar = "#" * int(WIDTH * frac)
        self.stream.write(f"\r{name} [{bar:<{WIDTH}}] {100 * frac:5.1f} %{tail}{ERASE}" + ("\n" if frac >= 1 else ""))
        self.stream.flush()
        self._ended = frac >= 1


def terminal_progress(label: str, stream: TextIO | None = None) -> Progress | None:
    """A :class:`Progress` on ``stream`` (standard error) if it is a terminal, else None."""
    stream = stream or sys.stderr
    return Progress(label, stream) if stream.isatty() else None
