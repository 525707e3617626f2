"""Layer 4, the pipeline: settings, the per-screen stages, :class:`Pipeline`, snapshots, one-line texts."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"Pipeline": ".core", "MonitorConfig": ".config", "PipelineSettings": ".config",
          "ScreenSnapshot": ".snapshot", "Stage": ".stage", "BaselineStore": ".stage", "Features": "..records",
          "Alert": "..records", "Output": "..records", "format_alert": ".text", "format_summary": ".text",
          "MAX_SCREENS": ".core"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
