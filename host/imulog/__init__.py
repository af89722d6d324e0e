"""imulog host tools: read imulog recordings, measure timing jitter, compute Allan deviation."""

from .allan import AllanResult, log_grid, oadev, octave_grid
from .jitter import JitterResult, jitter
from .reader import Recording, RecordingError

__all__ = [
    "AllanResult",
    "JitterResult",
    "Recording",
    "RecordingError",
    "jitter",
    "log_grid",
    "oadev",
    "octave_grid",
]
__version__ = "0.1.0"
