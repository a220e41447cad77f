"""Training loaders: clips, padding, splits, balancing, caching.

Names are imported on first use, so that the ``robonet`` command does not pay for importing
torch when it runs a subcommand that needs none.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "BalancedSampler": "sampler",
    "FrameCache": "cache",
    "LoaderConfig": "config",
    "parse_size": "config",
    "RoboNetDataset": "dataset",
    "compute_stats": "dataset",
    "split": "splits",
    "split_of": "splits",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)


def __dir__() -> list[str]:
    return __all__
