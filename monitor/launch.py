"""Starting a command (``python -m monitor``, ``python -m replay``): BLAS threads pinned, Ctrl-C one line.

Imports nothing of the project itself: the command's ``main`` is loaded by ``load`` after the
environment is set, so numpy sees it.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

__all__ = ["launch", "EXIT_INTERRUPTED"]

EXIT_INTERRUPTED = 130  # Ctrl-C


def launch(load: Callable[[], Callable[[], int]]) -> None:
    """Run ``load()()`` and exit with its code; Ctrl-C at any point, even while importing, is 130."""
    # the model's matrices are 6x6: BLAS threads only spin. Set before numpy loads
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        code = load()()
    except KeyboardInterrupt:  # outside run_main: while importing or parsing
        print("interrupted", file=sys.stderr, flush=True)
        code = EXIT_INTERRUPTED
    if code == EXIT_INTERRUPTED:  # interrupted (here, or in run_main, maybe inside a command's own import)
        sys.stdout.flush()
        sys.stderr.flush()
        # not sys.exit: an interrupt caught inside an import makes CPython re-raise SIGINT at exit
        os._exit(EXIT_INTERRUPTED)
    sys.exit(code)
