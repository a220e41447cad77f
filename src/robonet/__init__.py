"""RoboNet: store, catalog, load and learn from multi-robot experience."""

from __future__ import annotations

from robonet.errors import ConfigError, RoboNetError  # noqa: F401 - exported (see __all__)
from robonet.lazy import lazy_exports

__version__ = "0.1.0"

# Loaded on first use, so that `import robonet.models` (which imports this package first)
# does not pull in h5py and PyAV: models know no files.
_EXPORTS = {
    "Catalog": "catalog",
    "FormatError": "format",
    "Trajectory": "format",
    "TrajectoryFile": "format",
    "ValidationError": "format",
    "VideoError": "format",
    "open": "format",
    "read": "format",
    "write": "format",
}

__all__ = sorted(["ConfigError", "RoboNetError", "__version__", *_EXPORTS])
__getattr__, _ = lazy_exports(__name__, _EXPORTS)


def __dir__() -> list[str]:
    return __all__
