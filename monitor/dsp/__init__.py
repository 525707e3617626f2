"""Layer 2, signal processing: the Kalman resonator, demodulation into segments, the rolling window."""

from ..lazy import exports

# each name, and the module it is imported from when first used
_WHERE = {"Resonator": ".kalman", "Demodulator": ".demod", "SegmentEnd": ".demod", "Segment": ".window",
          "Rolling": ".window", "WindowAmplitudes": ".window", "amplitudes": ".window"}
__all__ = list(_WHERE)
__getattr__ = exports(__name__, _WHERE)
