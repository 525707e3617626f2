"""Streaming spring-fault monitor for mining vibrating screens.

The public API (imported on first use, so ``import monitor`` stays light)::

    from monitor import Pipeline, MonitorConfig, parse_block, replay
    p = Pipeline(MonitorConfig.load("settings.toml"))
    outputs = p.update(parse_block(payload))     # list[Output]: Features | Alert
    p.snapshot("s1"), p.summary("s1")            # what callers may read

Every error a user can cause is a :class:`MonitorError`. Layers, bottom up:
:mod:`monitor.constants` / :mod:`monitor.errors` / :mod:`monitor.records`,
:mod:`monitor.physics`, :mod:`monitor.dsp`, :mod:`monitor.diagnosis`,
:mod:`monitor.pipeline`, :mod:`monitor.io`, :mod:`monitor.live`,
:mod:`monitor.apps`; a module imports only from its own layer or lower ones.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .lazy import exports

if TYPE_CHECKING:
    from .errors import MonitorError
    from .io.contract import parse_block
    from .io.reader import RecordingReader
    from .io.recorder import Recorder
    from .io.rotating import RotatingRecorder
    from .io.replay import replay
    from .pipeline.config import MonitorConfig
    from .pipeline.core import Pipeline
    from .pipeline.snapshot import ScreenSnapshot
    from .records import Alert, CentroidBlock, Features, Output


_WHERE = {"Pipeline": ".pipeline.core", "MonitorConfig": ".pipeline.config", "ScreenSnapshot": ".pipeline.snapshot",
          "CentroidBlock": ".records", "Features": ".records", "Alert": ".records", "Output": ".records",
          "parse_block": ".io.contract", "Recorder": ".io.recorder", "RotatingRecorder": ".io.rotating",
          "RecordingReader": ".io.reader", "replay": ".io.replay", "MonitorError": ".errors"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
