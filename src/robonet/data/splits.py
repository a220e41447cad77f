"""Train/val/test splits decided per trajectory by a hash of its content.

A trajectory's split depends only on its sha256 and the seed, so adding or removing other
files never moves it; proportions hold within each source in expectation, as the
original's per-source 0.9/0.05/0.05 split did.
"""

from __future__ import annotations

import hashlib

from robonet.catalog.catalog import Catalog

SPLITS = ("train", "val", "test")
DEFAULT_FRACTIONS = (0.9, 0.05, 0.05)


def split_of(content_id: str, fractions: tuple[float, float, float] = DEFAULT_FRACTIONS, seed: int = 0) -> str:
    """'train', 'val' or 'test' for one trajectory."""
    if abs(sum(fractions) - 1.0) > 1e-9 or min(fractions) < 0:
        raise ValueError(f"split fractions must be >= 0 and sum to 1, got {fractions}")
    digest = hashlib.sha256(f"{seed}:{content_id}".encode()).digest()
    u = int.from_bytes(digest[:8], "big") / 2**64
    edge = 0.0
    for name, fraction in zip(SPLITS, fractions, strict=True):
        edge += fraction
        if u < edge:
            return name
    return SPLITS[-1]


def split(catalog: Catalog, fractions: tuple[float, float, float] = DEFAULT_FRACTIONS,
          seed: int = 0) -> dict[str, Catalog]:
    """{'train': Catalog, 'val': Catalog, 'test': Catalog} of a catalog selection."""
    names = catalog["sha256"].map(lambda sha: split_of(sha, fractions, seed))
    return {name: catalog[names == name] for name in SPLITS}
