"""``RoboNetDataset``: clips from a catalog selection as PyTorch tensors.

Each item is a dict:

- ``images``: (load_T, ncams, 3, H, W), uint8 (or float32 in [0, 1]), RGB;
- ``actions``: (load_T - 1, target_adim) float32; ``states``: (load_T, target_sdim) float32;
- ``file`` (catalog key), ``robot``, ``start`` (first frame), ``cams`` (camera indices);
- with ``config.tracks``: ``tracks`` (load_T, ncams, POINTS, 2) float32 pixel (row, col) at
  ``img_size`` of the tool and the objects, and ``track_valid`` (load_T, ncams, POINTS) bool
  (all false for a file without annotations).
- with ``config.tool_points``: ``tool_points`` (load_T, ncams, 3) float32, the commanded
  tool's footprint (row, col, lowness) at every frame (all zero for a file without them).
"""

from __future__ import annotations

import json
import os
import warnings
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import fsspec
import numpy as np
import torch
from torch.utils.data import Dataset

from robonet.atomic import write_bytes
from robonet.catalog.catalog import Catalog
from robonet.catalog.store import store_path
from robonet.data.adapt import fit_actions, fit_states, usable_length
from robonet.data.augment import color_jitter
from robonet.data.cache import FrameCache
from robonet.data.config import LoaderConfig
from robonet.data.tracks import POINTS, pixel_tracks, tool_footprints
from robonet.format.exceptions import FormatError
from robonet.format.hdf5 import TrajectoryFile

_ROW_FIELDS = ("path", "sha256", "robot", "state_T", "img_T", "action_T", "ncam", "adim", "sdim",
               "primitives", "low_bound", "high_bound")
_MAX_OPEN_FILES = 64


class RoboNetDataset(Dataset):
    """Clips of ``config.load_T`` frames at a seeded random start, from a catalog selection.

    Every file is checked against the config when the dataset is made (length, cameras,
    action/state dimensions), so a file that cannot be used fails here, by name, not in the
    middle of training. ``cache`` (a :class:`FrameCache` at ``config.img_size``) replaces
    decoding for the files it holds.
    """

    def __init__(self, catalog: Catalog, config: LoaderConfig | None = None,
                 cache: FrameCache | str | os.PathLike | None = None):
        self.config = config or LoaderConfig()
        self.catalog = catalog
        self.keys = list(catalog.index)
        self.rows = [dict(zip(_ROW_FIELDS, values, strict=True))
                     for values in zip(*(catalog.frame[f] if f in catalog.columns else [None] * len(catalog)
                                         for f in _ROW_FIELDS), strict=True)]
        self.cache = FrameCache(cache) if isinstance(cache, str | os.PathLike) else cache
        if self.cache is not None and self.cache.img_size != self.config.img_size:
            raise ValueError(f"cache holds {self.cache.img_size} frames, the config asks for {self.config.img_size}")
        for row in self.rows:
            self._check(row)
        self.epoch = 0
        self._open: OrderedDict[str, TrajectoryFile] = OrderedDict()
        self._fitted: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._annotations: dict[tuple[str, int], Any] = {}
        self._said_uncalibrated = False
        self._pid = os.getpid()
        self.stats = load_or_compute_stats(self) if self.config.normalize else None

    def _check(self, row: dict[str, Any]) -> None:
        cfg, path = self.config, row["path"]
        if usable_length(row) < cfg.load_T:
            raise FormatError(path, f"only {usable_length(row)} usable frames, clips need load_T={cfg.load_T}")
        if cfg.cams is not None and max(cfg.cams) >= row["ncam"]:
            raise FormatError(path, f"has {row['ncam']} cameras, the config asks for cameras {cfg.cams}")
        dummy_states = np.zeros((2, int(row["sdim"])))
        fit_states(dummy_states, cfg, path)
        fit_actions(np.zeros((1, int(row["adim"]))), dummy_states, row, cfg, path)

    def __len__(self) -> int:
        return len(self.rows)

    def set_epoch(self, epoch: int) -> None:
        """Draw new clip starts and cameras (seeded by config.seed, epoch and index)."""
        self.epoch = epoch

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_open": OrderedDict()}

    def _file(self, path: str) -> TrajectoryFile:
        if self._pid != os.getpid():  # a forked worker must not share its parent's handles
            self._open, self._pid = OrderedDict(), os.getpid()
        handle = self._open.pop(path, None) or TrajectoryFile(path)
        self._open[path] = handle
        if len(self._open) > _MAX_OPEN_FILES:
            self._open.popitem(last=False)[1].close()
        return handle

    def arrays(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Full-length (actions, states) of one file, at the target dimensions.

        Read and fitted once per process: they are small, and every clip of the file reuses them.
        """
        fitted = self._fitted.get(index)
        if fitted is None:
            fitted = self._fitted[index] = self._read_arrays(index)
        return fitted

    def _read_arrays(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        row = self.rows[index]
        cached = None if self.cache is None else self.cache.arrays(row["sha256"])
        if cached is None:
            f = self._file(row["path"])
            cached = f.states, f.actions
        states, actions = cached[0].astype(np.float64), cached[1].astype(np.float64)
        return fit_actions(actions, states, row, self.config, row["path"]), fit_states(states, self.config, row["path"])

    def tracks(self, index: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Full-length ``(tracks, valid)`` of one file (:func:`~robonet.data.tracks.pixel_tracks`);
        None without annotations."""
        return self._annotation(index, "tracks", pixel_tracks)

    def tool_points(self, index: int) -> np.ndarray | None:
        """Full-length commanded tool footprints of one file
        (:func:`~robonet.data.tracks.tool_footprints`); None without calibration, said once
        per dataset: a model that reads footprints learns nothing from such clips."""
        known = ("tool points", index) in self._annotations
        points = self._annotation(index, "tool points", tool_footprints)
        if points is None and not known and not self._said_uncalibrated:
            self._said_uncalibrated = True
            warnings.warn(f"{self.rows[index]['path']}: no usable camera matrices or tool pose, so its clips (and "
                          "those of any other such file) carry zero tool points", stacklevel=2)
        return points

    def _annotation(self, index: int, what: str, read: Callable[[TrajectoryFile, tuple[int, int]], Any]) -> Any:
        """``read(file, img_size)``, once per process and file. Malformed annotations are
        reported by name and the file is trained on without them."""
        key = (what, index)
        if key not in self._annotations:
            try:
                self._annotations[key] = read(self._file(self.rows[index]["path"]), self.config.img_size)
            except FormatError as exc:
                warnings.warn(f"{exc}; its clips carry no {what}", stacklevel=3)
                self._annotations[key] = None
        return self._annotations[key]

    def __getitem__(self, key: int | tuple[int, int]) -> dict[str, Any]:
        """Item ``key``: an index (its clip drawn from the epoch), or ``(index, draw)`` as a
        keyed :class:`~robonet.data.sampler.BalancedSampler` yields (drawn from ``draw``)."""
        index, draw = key if isinstance(key, tuple) else (key, self.epoch)
        cfg, row = self.config, self.rows[index]
        rng = np.random.default_rng([cfg.seed, draw, index])
        start = int(rng.integers(0, usable_length(row) - cfg.load_T + 1))
        stop = start + cfg.load_T
        cams = cfg.cams if cfg.cams is not None else [int(rng.integers(0, row["ncam"]))]
        images = np.stack([self._frames(row, cam, start, stop) for cam in cams], axis=1)
        if cfg.color_augment:
            images = color_jitter(images, cfg.color_augment, rng)
        actions, states = self.arrays(index)
        actions, states = actions[start : stop - 1], states[start:stop]
        if self.stats is not None:
            actions = (actions - self.stats["action_mean"]) / self.stats["action_std"]
            states = (states - self.stats["state_mean"]) / self.stats["state_std"]
        tensor = torch.from_numpy(np.ascontiguousarray(images.transpose(0, 1, 4, 2, 3)))
        if cfg.image_dtype == "float32":
            tensor = tensor.float().div_(255)
        item = {
            "images": tensor,
            "actions": torch.from_numpy(actions.astype(np.float32)),
            "states": torch.from_numpy(states.astype(np.float32)),
            "file": self.keys[index],
            "robot": str(row["robot"]),
            "start": start,
            "cams": torch.tensor(cams),
        }
        if cfg.tracks:
            found = self.tracks(index)
            if found is None:
                item["tracks"] = torch.zeros(cfg.load_T, len(cams), POINTS, 2)
                item["track_valid"] = torch.zeros(cfg.load_T, len(cams), POINTS, dtype=torch.bool)
            else:
                item["tracks"] = torch.from_numpy(found[0][start:stop][:, cams])
                item["track_valid"] = torch.from_numpy(found[1][start:stop][:, cams])
        if cfg.tool_points:
            points = self.tool_points(index)
            item["tool_points"] = torch.zeros(cfg.load_T, len(cams), 3) if points is None \
                else torch.from_numpy(points[start:stop][:, cams])
        return item

    def _frames(self, row: dict[str, Any], cam: int, start: int, stop: int) -> np.ndarray:
        if self.cache is not None:
            cached = self.cache.get(row["sha256"], cam, start, stop)
            if cached is not None:
                return cached
        return self._file(row["path"]).frames(cam, start, stop, size=self.config.img_size)


def _stats_name(dataset: RoboNetDataset) -> str:
    import hashlib

    cfg = dataset.config
    h = hashlib.sha256()
    for sha in sorted(r["sha256"] for r in dataset.rows):
        h.update(sha.encode())
    h.update(json.dumps([cfg.target_adim, cfg.target_sdim, cfg.pad_actions, cfg.truncate_actions,
                         cfg.pad_states, cfg.truncate_states, cfg.impute_autograsp]).encode())
    return f"stats-{h.hexdigest()[:16]}.json"


def compute_stats(dataset: RoboNetDataset) -> dict[str, np.ndarray]:
    """Per-dimension mean and std of actions and states over every step of every file."""
    actions, states = zip(*(dataset.arrays(i) for i in range(len(dataset))), strict=True)
    out = {}
    for name, values in (("action", np.concatenate(actions)), ("state", np.concatenate(states))):
        out[f"{name}_mean"] = values.mean(axis=0)
        # A constant (e.g. zero-padded) dimension gets std 1 so it stays zero, not inf.
        std = values.std(axis=0)
        out[f"{name}_std"] = np.where(std > 1e-8, std, 1.0)
    return out


def load_or_compute_stats(dataset: RoboNetDataset) -> dict[str, np.ndarray]:
    """Statistics stored beside the catalog (``.robonet/stats-<digest>.json``), computed once."""
    root = dataset.catalog.root
    if root is None:
        return compute_stats(dataset)
    path = store_path(root, _stats_name(dataset))
    fs, fs_path = fsspec.core.url_to_fs(path)
    if fs.exists(fs_path):
        with fs.open(fs_path, "r") as f:
            return {k: np.asarray(v) for k, v in json.load(f).items()}
    stats = compute_stats(dataset)
    write_bytes(path, json.dumps({k: v.tolist() for k, v in stats.items()}).encode())
    return stats
