"""A package's names imported on first use (PEP 562), so that importing one module of a layer does not
import the whole layer: ``python -m monitor run --duration -1`` refuses its option before scipy loads.

>>> getattr_ = exports("monitor", {"MonitorError": ".errors"})
>>> getattr_("MonitorError").__name__
'MonitorError'
>>> getattr_("nothing")
Traceback (most recent call last):
AttributeError: module 'monitor' has no attribute 'nothing'
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["exports"]


def exports(package: str, where: dict[str, str]) -> Callable[[str], Any]:
    """The package's ``__getattr__``: name → the (relative) module that defines it, imported when first asked."""
    def __getattr__(name: str) -> Any:
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(where[name], package), name)

    return __getattr__
