"""Balanced sampling across sources (by default, one source per robot)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
from torch.utils.data import Sampler

from robonet.data.dataset import RoboNetDataset


class BalancedSampler(Sampler[int]):
    """Draws a source by weight, then a trajectory of that source uniformly, with replacement.

    Sources are the distinct values of the ``by`` columns of the dataset's catalog (any
    attribute or combination); ``weights`` maps a source (a value, or a tuple of values for
    several columns) to its weight, uniform by default. With ``rank``/``world_size`` each
    process of a distributed run draws its own stream of ``num_samples`` indices; call
    :meth:`set_epoch` every epoch for fresh draws.

    ``keyed=True`` yields ``(index, position)`` keys instead: the dataset then draws each
    clip from the position in the stream, so a run resumed with ``start=position`` sees
    exactly the clips the uninterrupted run would have seen.
    """

    def __init__(
        self,
        dataset: RoboNetDataset,
        by: str | Sequence[str] = "robot",
        weights: dict | None = None,
        num_samples: int | None = None,
        seed: int = 0,
        rank: int = 0,
        world_size: int = 1,
        keyed: bool = False,
        start: int = 0,
    ):
        columns = [by] if isinstance(by, str) else list(by)
        frame = dataset.catalog.frame
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise KeyError(f"catalog has no column(s) {missing} to balance by")
        keys = frame[columns].astype(str).agg(tuple, axis=1).map(lambda k: k[0] if len(k) == 1 else k)
        self.sources = sorted(set(keys))
        self.members = [np.flatnonzero((keys == s).to_numpy()) for s in self.sources]
        w = np.array([1.0 if weights is None else float(weights.get(s, 0.0)) for s in self.sources])
        if w.sum() <= 0:
            raise ValueError(f"weights {weights} give no source a positive weight; sources are {self.sources}")
        self.probabilities = w / w.sum()
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} outside world size {world_size}")
        self.num_samples = -(-len(dataset) // world_size) if num_samples is None else num_samples
        self.seed, self.rank, self.world_size, self.epoch = seed, rank, world_size, 0
        self.keyed, self.start = keyed, start

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.num_samples - self.start

    def __iter__(self) -> Iterator[int | tuple[int, int]]:
        rng = np.random.default_rng([self.seed, self.epoch, self.rank, self.world_size])
        sources = rng.choice(len(self.sources), size=self.num_samples, p=self.probabilities)
        for position, s in enumerate(sources):
            index = int(self.members[s][rng.integers(len(self.members[s]))])
            if position < self.start:
                continue
            yield (index, position * self.world_size + self.rank) if self.keyed else index
