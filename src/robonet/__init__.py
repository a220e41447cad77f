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


def __getattr__(name: str) -> object:
    # Lazily, so that `import robonet` stays the reader's imports only.
    if name == "Catalog":
        from robonet.catalog import Catalog

        return Catalog
    raise AttributeError(f"module 'robonet' has no attribute {name!r}")


__all__ = [
    "Catalog",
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
