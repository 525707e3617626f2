"""Layer 4, the pipeline: settings, the per-screen stages, :class:`Pipeline`, snapshots, one-line texts."""

from ..records import Alert, Features, Output
from .config import MonitorConfig, PipelineSettings
from .core import MAX_SCREENS, Pipeline
from .snapshot import ScreenSnapshot
from .stage import BaselineStore, Stage
from .text import format_alert, format_summary

__all__ = ["Pipeline", "MonitorConfig", "PipelineSettings", "ScreenSnapshot", "Stage", "BaselineStore",
           "Features", "Alert", "Output", "format_alert", "format_summary", "MAX_SCREENS"]
