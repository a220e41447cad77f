"""From a run's config to datasets: catalog selection, split, loader settings, cache."""

from __future__ import annotations

from robonet.catalog.catalog import Catalog
from robonet.data.cache import FrameCache, default_cache_dir
from robonet.data.config import LoaderConfig
from robonet.data.dataset import RoboNetDataset
from robonet.data.splits import split
from robonet.errors import RoboNetError
from robonet.train.config import TrainConfig


def loader_config(cfg: TrainConfig, seed_offset: int = 0) -> LoaderConfig:
    return LoaderConfig(load_T=cfg.load_T, img_size=cfg.img_size, target_adim=cfg.target_adim,
                        target_sdim=cfg.target_sdim, tracks=cfg.track_weight > 0, tool_points=cfg.tool_points,
                        seed=cfg.seed + seed_offset)


def selection(cfg: TrainConfig, progress: bool = True) -> Catalog:
    cat = Catalog.build(cfg.data, progress=progress)
    if cfg.where:
        cat = cat.query(cfg.where)
    if not len(cat):
        raise RoboNetError(f"{cfg.data}: no trajectory matches {cfg.where!r}" if cfg.where
                           else f"{cfg.data}: no readable trajectory files in this folder")
    return cat


def datasets(cfg: TrainConfig, names: tuple[str, ...] = ("train", "val"),
             progress: bool = True, fallback: bool = True) -> dict[str, RoboNetDataset]:
    """The run's datasets by split name. An empty split (a small collection) is reported, not hidden:
    it falls back to the train split with a warning, or with ``fallback=False`` (a metric that
    names its split) raises :class:`RoboNetError`."""
    cat = selection(cfg, progress)
    parts = split(cat, seed=cfg.seed)
    cache = None
    if cfg.cache:
        directory = default_cache_dir(cat.root or cfg.data, cfg.img_size)
        cache = FrameCache(directory) if directory.exists() else FrameCache.build(cat, cfg.img_size, progress=progress)
    out = {}
    for offset, name in enumerate(names):
        part = parts[name]
        if not len(part):
            if not fallback:
                raise RoboNetError(f"{cfg.data}: the {name} split is empty ({len(cat)} trajectories, "
                                   + ", ".join(f"{len(v)} {k}" for k, v in parts.items())
                                   + "); evaluate another split with --split")
            print(f"warning: the {name} split of {cfg.data} is empty ({len(cat)} trajectories); using train")
            part = parts["train"] if len(parts["train"]) else cat
        out[name] = RoboNetDataset(part, loader_config(cfg, offset), cache=cache)
    return out
