"""The object model's samples: for each sampled tool path at a pushing start, the commanded
footprints, a glimpse of the object, and where the simulator really took it.

One ``.npz`` per start (:func:`robonet.control.motion_data.collect_motion_samples` writes
them). A file is checked before its arrays are read: each array's header must name the
dtype and a shape its stored bytes can hold, so a small hostile file cannot make us allocate
what its header claims.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from robonet.atomic import atomic_path
from robonet.data.tracks import FOOTPRINT_COLUMNS
from robonet.errors import RoboNetError

STILL_PX = 0.5  # the object's end point moved less than this: a push that did not happen
PATTERN = "motion_*.npz"  # a folder's sample files, one per start (or episode)


def start_file(robot: str, index: int) -> str:
    """The file name a collection gives ``robot``'s ``index``-th start (it matches :data:`PATTERN`)."""
    return f"motion_{robot}_{index:05d}.npz"

# name: (dtype, rank); every array has one row per sample.
_ARRAYS = {"start": (np.float32, 2), "footprints": (np.float32, 3), "glimpse": (np.uint8, 4),
           "track": (np.float32, 3), "group": (np.int64, 1)}


class SamplesError(RoboNetError):
    """A motion-samples file (or a set of samples) is malformed."""


@dataclass(frozen=True)
class MotionSamples:
    """N samples: ``start`` (N, 2) the object's pixel (row, col) before the path,
    ``footprints`` (N, T + 1, 4) the commanded tool's (row, col, lowness, heading) now and
    after each step, ``glimpse`` (N, C, P, P) uint8 the frame around the object, ``track`` (N, T, 2) the
    object's pixel after each step, ``group`` (N,) the start each sample came from."""

    start: np.ndarray
    footprints: np.ndarray
    glimpse: np.ndarray
    track: np.ndarray
    group: np.ndarray

    def __post_init__(self) -> None:
        problem = _problem({f.name: getattr(self, f.name) for f in fields(self)})
        if problem:
            raise SamplesError(problem)

    def __len__(self) -> int:
        return len(self.start)

    def moved(self) -> np.ndarray:
        """(N,) bool: the samples whose path moved the object's end point at least STILL_PX."""
        return np.linalg.norm(self.track[:, -1] - self.start, axis=-1) >= STILL_PX

    def subset(self, index: np.ndarray) -> MotionSamples:
        return MotionSamples(*(getattr(self, f.name)[index] for f in fields(self)))

    def tensors(self) -> tuple:
        """(start, footprints, glimpse in [0, 1], track) as float torch tensors."""
        import torch  # the samples are read by benchmarks that need no torch

        return (torch.from_numpy(self.start), torch.from_numpy(self.footprints),
                torch.from_numpy(self.glimpse).float().div(255), torch.from_numpy(self.track))

    def digest(self) -> str:
        """A SHA-256 of every array (dtype, shape and values, in field order): two collections
        made alike, on two machines, are the same samples only if their digests agree."""
        h = hashlib.sha256()
        for f in fields(self):
            array = np.ascontiguousarray(getattr(self, f.name))
            h.update(f"{f.name}:{array.dtype.str}:{array.shape};".encode())
            h.update(array.tobytes())
        return h.hexdigest()

    @staticmethod
    def concat(parts: list[MotionSamples]) -> MotionSamples:
        if not parts:
            raise SamplesError("no samples to join")
        return MotionSamples(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(MotionSamples)))

    def save(self, path: str | os.PathLike) -> None:
        """Write atomically: a collection stopped midway leaves whole files or none."""
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path: str | os.PathLike) -> MotionSamples:
        """Read ``path``; a file that is not such samples raises :class:`SamplesError` naming it."""
        path = Path(path)
        try:
            with zipfile.ZipFile(path) as archive:
                arrays = {name: _read(archive, name) for name in _ARRAYS}
        except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
            raise SamplesError(f"{path}: not a motion-samples file ({exc})") from None
        try:
            return cls(**arrays)
        except SamplesError as exc:
            raise SamplesError(f"{path}: {exc}") from None


def sample_files(folder: str | os.PathLike) -> list[Path]:
    """The sample files ``robonet object collect`` wrote in ``folder``, in order."""
    return sorted(Path(folder).glob(PATTERN))


def load_files(paths: list[Path]) -> MotionSamples:
    """The sample files ``paths`` as one set, each file its own group: a file holds one start
    (or one episode), and the groups its collection numbered it with need not be apart from
    another collection's, or from the same folder's collected again with more starts."""
    parts = [MotionSamples.load(p) for p in paths]
    return MotionSamples.concat([replace(part, group=np.full(len(part), k, np.int64)) for k, part in enumerate(parts)])


def load_folders(folders: list[str]) -> MotionSamples:
    """Every sample file of ``folders`` as one set (:func:`load_files`)."""
    files = [p for folder in folders for p in sample_files(folder)]
    if not files:
        raise SamplesError(f"no {PATTERN} samples in {', '.join(map(str, folders))} "
                           "(robonet object collect makes them)")
    return load_files(files)


def _read(archive: zipfile.ZipFile, name: str) -> np.ndarray:
    dtype, rank = _ARRAYS[name]
    try:
        info = archive.getinfo(f"{name}.npy")
    except KeyError:
        raise ValueError(f"no {name!r} array") from None
    with archive.open(info) as member:
        version = np.lib.format.read_magic(member)
        header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, fortran, stored = header(member)
        if stored != np.dtype(dtype) or len(shape) != rank or fortran:
            raise ValueError(f"{name!r} is {stored} of rank {len(shape)}, expected {np.dtype(dtype)} of rank {rank}")
        need = int(np.prod(shape, dtype=np.int64)) * stored.itemsize
        if need > info.file_size:
            raise ValueError(f"{name!r} claims {need} bytes but {info.file_size} are stored")
        data = member.read(need)
    if len(data) != need:
        raise ValueError(f"{name!r} is truncated")
    return np.frombuffer(data, dtype=stored).reshape(shape).copy()


def _problem(arrays: dict[str, np.ndarray]) -> str | None:
    """What is wrong with these arrays as samples, or None."""
    for name, (dtype, rank) in _ARRAYS.items():
        a = arrays[name]
        if not isinstance(a, np.ndarray) or a.dtype != dtype or a.ndim != rank:
            return f"{name} must be a {np.dtype(dtype)} array of rank {rank}"
    start, footprints, glimpse, track = (arrays[k] for k in ("start", "footprints", "glimpse", "track"))
    n = len(start)
    if any(len(a) != n for a in arrays.values()):
        return "the arrays hold different numbers of samples: " + ", ".join(f"{k} {len(a)}" for k, a in arrays.items())
    if start.shape[1] != 2 or track.shape[2] != 2:
        return "start and track must hold (row, col)"
    if footprints.shape[2] != len(FOOTPRINT_COLUMNS):
        old = " (collected before the tool's heading was recorded: collect again)" if footprints.shape[2] == 3 else ""
        return f"footprints must hold (row, col, lowness, heading), got {footprints.shape[2]} columns{old}"
    if footprints.shape[1] != track.shape[1] + 1 or track.shape[1] < 1:
        return f"footprints must hold one more step than track (got {footprints.shape[1]} and {track.shape[1]})"
    if glimpse.shape[2] != glimpse.shape[3]:
        return f"glimpses must be square, got {glimpse.shape[2]}x{glimpse.shape[3]}"
    if not all(np.isfinite(a).all() for a in (start, footprints, track)):
        return "positions must be finite"
    return None
