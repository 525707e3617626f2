"""Layer 2, signal processing: the Kalman resonator, demodulation into segments, the rolling window."""

from .demod import Demodulator, SegmentEnd
from .kalman import Resonator
from .window import Rolling, Segment, WindowAmplitudes, amplitudes

__all__ = ["Resonator", "Demodulator", "SegmentEnd", "Segment", "Rolling", "WindowAmplitudes", "amplitudes"]
