"""Training loaders: clips, padding, splits, balancing, caching."""

from robonet.data.cache import FrameCache
from robonet.data.config import LoaderConfig, parse_size
from robonet.data.dataset import RoboNetDataset, compute_stats
from robonet.data.sampler import BalancedSampler
from robonet.data.splits import split, split_of

__all__ = [
    "BalancedSampler",
    "FrameCache",
    "LoaderConfig",
    "RoboNetDataset",
    "compute_stats",
    "parse_size",
    "split",
    "split_of",
]
