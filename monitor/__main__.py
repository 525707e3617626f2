from collections.abc import Callable

from monitor.launch import launch


def _load() -> Callable[[], int]:
    from .apps.cli import main

    return main


launch(_load)
