"""Training loaders: clips, padding, splits, balancing, caching.

Names are imported on first use, so that the ``robonet`` command does not pay for importing
torch when it runs a subcommand that needs none.
"""

from __future__ import annotations

from robonet.lazy import lazy_exports

_EXPORTS = {
    "BalancedSampler": "sampler",
    "FrameCache": "cache",
    "LoaderConfig": "config",
    "RoboNetDataset": "dataset",
    "compute_stats": "dataset",
    "split": "splits",
    "split_of": "splits",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
