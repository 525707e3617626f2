"""Layer 5, input and output: the contract, feeding payloads, schemas, MCAP recording and reading,
the baseline files, the replay engine."""

from .baseline_store import BaselineFiles
from .contract import DEFAULT_PREFIX, encode_block, key, parse_block, screen_of_key
from .feed import feed
from .reader import RecordedMessage, RecordingReader
from .recorder import Recorder, record_outputs
from .rotating import RotatingRecorder
from .replay import FileReport, ReplayResult, replay

__all__ = ["parse_block", "encode_block", "key", "screen_of_key", "DEFAULT_PREFIX", "feed", "Recorder",
           "RotatingRecorder", "record_outputs", "RecordingReader", "RecordedMessage", "BaselineFiles", "replay",
           "ReplayResult", "FileReport"]
