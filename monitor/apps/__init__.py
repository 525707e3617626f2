"""Layer 7, the applications: the ``monitor`` command line, demo, evaluate, bench, paper report, simulate."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"main": ".cli"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
