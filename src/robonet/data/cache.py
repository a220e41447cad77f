"""A decoded-frame cache: every camera of every trajectory at the training resolution.

One memory-mapped ``frames.npy`` of shape (total frames, H, W, 3) uint8 and an index that
maps (sha256, camera) to a run of rows, plus every file's raw states and actions, so a
cached sample touches no HDF5 file at all. Built once, in parallel, with a progress bar;
keyed by content hash, so a changed file misses the cache instead of reading stale frames.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from robonet.atomic import atomic_dir, is_url, process_own, remove_stale
from robonet.catalog.catalog import Catalog
from robonet.catalog.store import index_dir, user_cache_dir
from robonet.format.hdf5 import TrajectoryFile
from robonet.parallel import map_progress

FRAMES = "frames.npy"
INDEX = "index.parquet"
ARRAYS = "arrays.npz"
INFO = "info.json"


def default_cache_dir(root: str, img_size: tuple[int, int]) -> Path:
    """``cache-HxW`` in the collection's index folder (``robonet.catalog.store.index_dir``);
    a user cache dir for URLs, whose frames are decoded to local disk."""
    name = f"cache-{img_size[0]}x{img_size[1]}"
    if is_url(root):
        return user_cache_dir() / root.replace("://", "_").replace("/", "_") / name
    return Path(index_dir(root)) / name


def _decode(job: tuple[str, list[tuple[int, int, int]], tuple[int, int]]):
    """Decode one file's cameras; return (error, frames per camera, states, actions).

    The builder writes the frames, not the worker: a worker then needs no file of the
    builder's, so it may run on another machine of a cluster.
    """
    path, runs, img_size = job
    try:
        with TrajectoryFile(path) as f:
            return None, [f.frames(cam, 0, length, size=img_size) for cam, _, length in runs], f.states, f.actions
    except Exception as exc:  # noqa: BLE001 - reported per file, the rest of the cache is built
        return f"{path}: {exc}", None, None, None


class FrameCache:
    """Frames at one resolution for a set of trajectories, memory-mapped read-only."""

    def __init__(self, directory: str | os.PathLike):
        self.directory = Path(directory)
        info = json.loads((self.directory / INFO).read_text())
        self.img_size: tuple[int, int] = tuple(info["img_size"])  # type: ignore[assignment]
        index = pd.read_parquet(self.directory / INDEX)
        self._runs = {(sha, int(cam)): (int(o), int(n)) for sha, cam, o, n in
                      zip(index["sha256"], index["cam"], index["offset"], index["length"], strict=True)}
        with np.load(self.directory / ARRAYS) as arrays:
            self._arrays = {key: arrays[key] for key in arrays.files}
        self._frames: np.ndarray | None = None  # opened lazily: once per worker process

    @property
    def frames(self) -> np.ndarray:
        if self._frames is None:
            self._frames = np.load(self.directory / FRAMES, mmap_mode="r")
        return self._frames

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_frames": None}

    def __len__(self) -> int:
        return len(self._runs)

    def __contains__(self, key: tuple[str, int]) -> bool:
        return key in self._runs

    def get(self, sha256: str, cam: int, start: int, stop: int) -> np.ndarray | None:
        """Frames start:stop of one camera, or None when the cache does not hold them."""
        run = self._runs.get((sha256, cam))
        if run is None or stop > run[1]:
            return None
        return np.asarray(self.frames[run[0] + start : run[0] + stop])

    def arrays(self, sha256: str) -> tuple[np.ndarray, np.ndarray] | None:
        """The file's raw (states, actions), or None when the cache does not hold them."""
        states = self._arrays.get(f"{sha256}/states")
        return None if states is None else (states, self._arrays[f"{sha256}/actions"])

    @classmethod
    def build(
        cls,
        catalog: Catalog,
        img_size: tuple[int, int] = (48, 64),
        directory: str | os.PathLike | None = None,
        workers: int | None = None,
        progress: bool = True,
        executor: str = "local",
    ) -> FrameCache:
        """Decode every camera of every trajectory in ``catalog`` at ``img_size`` into a cache.

        The cache appears complete or not at all (built in a temporary folder, then renamed).
        Files that fail to decode are left out and listed in ``info.json`` under ``failed``.
        """
        if directory is None:
            if catalog.root is None:
                raise ValueError("catalog has no root: pass the cache directory")
            directory = default_cache_dir(catalog.root, img_size)
        directory = Path(directory)
        if catalog.root is not None and process_own(catalog.root):
            workers, executor = 1, "local"
        frame = catalog.frame.drop_duplicates("sha256")
        runs, jobs, offset = [], [], 0
        for sha, path, ncam, img_T in zip(frame["sha256"], frame["path"], frame["ncam"], frame["img_T"], strict=True):
            file_runs = []
            for cam in range(int(ncam)):
                file_runs.append((cam, offset, int(img_T)))
                runs.append({"sha256": sha, "cam": cam, "offset": offset, "length": int(img_T)})
                offset += int(img_T)
            jobs.append((path, file_runs))
        remove_stale(directory.parent)  # the half-built caches of killed builds
        with atomic_dir(directory) as tmp:
            out = np.lib.format.open_memmap(tmp / FRAMES, mode="w+", dtype=np.uint8, shape=(offset, *img_size, 3))
            payload = [(path, file_runs, img_size) for path, file_runs in jobs]
            desc = f"cache {img_size[0]}x{img_size[1]}"
            failed, bad_shas, arrays = [], set(), {}
            results = map_progress(_decode, payload, workers, desc=desc, unit="traj", progress=progress,
                                   min_items=2, executor=executor)
            for sha, (_, file_runs), (error, frames, states, actions) in zip(frame["sha256"], jobs, results,
                                                                             strict=True):
                if error:
                    failed.append(error)
                    bad_shas.add(sha)
                    continue
                for (_, start, length), decoded in zip(file_runs, frames, strict=True):
                    out[start : start + length] = decoded
                arrays[f"{sha}/states"], arrays[f"{sha}/actions"] = states, actions
            out.flush()
            del out
            np.savez(tmp / ARRAYS, **arrays)
            index = pd.DataFrame([r for r in runs if r["sha256"] not in bad_shas])
            index.to_parquet(tmp / INDEX)
            (tmp / INFO).write_text(json.dumps({"img_size": list(img_size), "frames": offset,
                                                "trajectories": len(frame) - len(bad_shas), "failed": failed}))
        return cls(directory)
