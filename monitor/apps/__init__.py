"""Layer 7, the applications: the ``monitor`` command line, demo, evaluate, bench, paper report, simulate."""

from .cli import main

__all__ = ["main"]
