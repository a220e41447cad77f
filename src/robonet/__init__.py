"""RoboNet: store, catalog, load and learn from multi-robot experience."""

from robonet.format import (
    FormatError,
    RoboNetError,
    Trajectory,
    TrajectoryFile,
    ValidationError,
    VideoError,
    open,
    read,
    write,
)

__version__ = "0.1.0"

__all__ = [
    "FormatError",
    "RoboNetError",
    "Trajectory",
    "TrajectoryFile",
    "ValidationError",
    "VideoError",
    "__version__",
    "open",
    "read",
    "write",
]
