"""Layer 5, input and output: the contract, feeding payloads, schemas, MCAP recording and reading,
the baseline files, the replay engine."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"parse_block": ".contract", "encode_block": ".contract", "key": ".contract",
          "screen_of_key": ".contract", "DEFAULT_PREFIX": ".contract", "Recorder": ".recorder",
          "RotatingRecorder": ".rotating", "record_outputs": ".recorder", "RecordingReader": ".reader",
          "RecordedMessage": ".reader", "BaselineFiles": ".baseline_store",
          "ReplayResult": ".replay", "FileReport": ".replay"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
