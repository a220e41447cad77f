"""LeRobot datasets (format v3.0, lerobot 0.4): export a RoboNet selection, import one back.

Written and read with pyarrow and PyAV alone, so neither direction needs lerobot or its torch
pins; the tests load every export with the real ``LeRobotDataset`` (docs/interop.md).

Layout of an export (what ``LeRobotDataset(repo_id, root=OUT)`` reads offline):

- ``data/chunk-CCC/file-FFF.parquet``: one row per frame, ``observation.state``, ``action``
  (the action taken after the frame; zeros after the last, which has none), ``timestamp``,
  ``frame_index``, ``episode_index``, ``index``, ``task_index``. One file per chunk of
  :data:`CHUNK` episodes.
- ``videos/observation.images.KEY/chunk-CCC/file-FFF.mp4``: one H.264 file per episode and
  camera, a keyframe every 2 frames (LeRobot seeks to each frame it loads).
- ``meta/info.json``, ``meta/stats.json``, ``meta/tasks.parquet`` and
  ``meta/episodes/chunk-000/file-000.parquet``: one row per episode with its place in the data
  and video files and the RoboNet attributes (``robonet/...`` columns; ``robonet/metadata``
  holds every attribute as JSON, so an import restores the file's metadata and actions).
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import av
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from robonet.atomic import atomic_dir, is_url
from robonet.errors import RoboNetError
from robonet.format import Trajectory, write
from robonet.format.video import encode_mp4
from robonet.interop.remote import local_input, local_output
from robonet.interop.selection import Selection, camera_key
from robonet.progress import progress_bar

CODEBASE_VERSION = "v3.0"
CHUNK = 1000  # episodes per chunk directory, LeRobot's default
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
GOP = 2
QUANTILES = (1, 10, 50, 90, 99)
# Attributes with a column of their own, for filtering without parsing JSON.
ATTRIBUTE_COLUMNS = ("robot", "gripper", "camera_configuration", "policy_desc", "action_space")
# A feature name becomes a directory name under videos/: only plain names are accepted.
_KEY = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")
_INT = ("frame_index", "episode_index", "index", "task_index")


@dataclass(frozen=True)
class LeRobotExport:
    """The dataset's root, its episode and frame counts, and the files left out (file, why)."""

    directory: str
    episodes: int
    frames: int
    skipped: list[tuple[str, str]]


def _video_key(i: int) -> str:
    return f"observation.images.{camera_key(i)}"


def _names(text: Any, dim: int, prefix: str) -> list[str]:
    names = [n.strip() for n in str(text or "").split(",") if n.strip()]
    return names if len(names) == dim else [f"{prefix}_{i}" for i in range(dim)]


class _Stats:
    """Running per-feature statistics in LeRobot's stats.json form. Vectors are kept (a
    frame's state and action are a few floats); images are counted in 256-bin histograms per
    channel, so their quantiles are exact."""

    def __init__(self) -> None:
        self.vectors: dict[str, list[np.ndarray]] = {}
        self.hist: dict[str, np.ndarray] = {}

    def add_vector(self, name: str, values: np.ndarray) -> None:
        self.vectors.setdefault(name, []).append(np.asarray(values, np.float64).reshape(len(values), -1))

    def add_images(self, name: str, frames: np.ndarray) -> None:
        hist = self.hist.setdefault(name, np.zeros((3, 256), np.int64))
        for c in range(3):
            hist[c] += np.bincount(frames[..., c].ravel(), minlength=256)

    def to_json(self) -> dict:
        out: dict[str, dict] = {}
        for name, parts in self.vectors.items():
            x = np.concatenate(parts)
            out[name] = {"min": x.min(0), "max": x.max(0), "mean": x.mean(0), "std": x.std(0), "count": [len(x)],
                         **{f"q{q:02d}": np.quantile(x, q / 100, axis=0) for q in QUANTILES}}
        levels = np.arange(256) / 255.0
        for name, hist in self.hist.items():
            n = hist.sum(1, keepdims=True)
            mean = (hist * levels).sum(1) / n[:, 0]
            std = np.sqrt((hist * (levels - mean[:, None]) ** 2).sum(1) / n[:, 0])
            cdf = np.cumsum(hist, 1) / n

            def per_channel(v: np.ndarray) -> list:
                return np.asarray(v, np.float64).reshape(3, 1, 1).tolist()

            out[name] = {"min": per_channel([levels[np.nonzero(h)[0][0]] for h in hist]),
                         "max": per_channel([levels[np.nonzero(h)[0][-1]] for h in hist]),
                         "mean": per_channel(mean), "std": per_channel(std), "count": [int(n[0, 0])],
                         **{f"q{q:02d}": per_channel([levels[np.searchsorted(c, q / 100)] for c in cdf])
                            for q in QUANTILES}}
        return {k: {s: np.asarray(v).tolist() for s, v in d.items()} for k, d in out.items()}


def _fixed_list(values: np.ndarray) -> pa.Array:
    values = np.ascontiguousarray(values, np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), values.shape[1])


def _tasks_table(tasks: list[str]) -> pa.Table:
    """meta/tasks.parquet as pandas writes it: the task text is the index, which is how
    LeRobot maps ``task_index`` back to the text."""
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()),
                      "__index_level_0__": pa.array(tasks, pa.string())})
    pandas_meta = {"index_columns": ["__index_level_0__"], "column_indexes": [], "pandas_version": "2.2.0",
                   "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                                "numpy_type": "int64", "metadata": None},
                               {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                                "numpy_type": "object", "metadata": None}]}
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


def export_lerobot(selection: Selection, out: str | os.PathLike, fps: int = 10, lossless: bool = False,
                   progress: bool = True) -> LeRobotExport:
    """Write ``selection`` as a LeRobot dataset at ``out``, a new directory or fsspec URL (it
    is written beside it and renamed into place, or uploaded once complete, so an interrupted
    export leaves nothing half-made).

    ``lossless`` stores frames exactly (H.264 in RGB at qp 0); the default is LeRobot's usual
    yuv420p, which loses a little colour."""
    with local_output(out) as target:
        if target.exists():
            raise RoboNetError(f"{target} exists: remove it or export to another --out")
        with atomic_dir(target) as work:
            result = _write(selection, work, fps, lossless, progress)
    return LeRobotExport(os.fspath(out), result[0], result[1], list(selection.skipped))


def _write(selection: Selection, root: Path, fps: int, lossless: bool, progress: bool) -> tuple[int, int]:
    lay = selection.layout
    stats = _Stats()
    tasks: dict[str, int] = {}
    episodes: list[dict[str, Any]] = []
    rows: list[pa.Table] = []
    robots: set[str] = set()
    frames_total = 0

    def flush_data(chunk: int) -> None:
        path = root / DATA_PATH.format(chunk_index=chunk, file_index=0)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.concat_tables(rows), path)
        rows.clear()

    for ep in selection.episodes(progress=progress, desc="lerobot"):
        e = len(episodes)
        chunk, file = divmod(e, CHUNK)
        if file == 0 and rows:  # a new chunk: the last one's frames are complete
            flush_data(chunk - 1)
        T = ep.T
        meta = ep.metadata
        robots.add(str(meta.get("robot", "")))
        task = str(meta.get("policy_desc") or "explore")
        task_index = tasks.setdefault(task, len(tasks))
        index = np.arange(frames_total, frames_total + T, dtype=np.int64)
        frame_index = np.arange(T, dtype=np.int64)
        timestamp = (frame_index / fps).astype(np.float32)
        rows.append(pa.table({
            "observation.state": _fixed_list(ep.states), "action": _fixed_list(ep.actions),
            "timestamp": pa.array(timestamp), "frame_index": pa.array(frame_index),
            "episode_index": pa.array(np.full(T, e, np.int64)), "index": pa.array(index),
            "task_index": pa.array(np.full(T, task_index, np.int64)),
        }))
        row: dict[str, Any] = {"episode_index": e, "tasks": [task], "length": T,
                               "data/chunk_index": chunk, "data/file_index": 0,
                               "dataset_from_index": frames_total, "dataset_to_index": frames_total + T}
        for i, images in enumerate(ep.images):
            key = _video_key(i)
            path = root / VIDEO_PATH.format(video_key=key, chunk_index=chunk, file_index=file)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(encode_mp4(images, fps=fps, lossless=lossless, gop=GOP))
            row |= {f"videos/{key}/chunk_index": chunk, f"videos/{key}/file_index": file,
                    f"videos/{key}/from_timestamp": 0.0, f"videos/{key}/to_timestamp": T / fps}
            stats.add_images(key, images)
        row |= {"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                "robonet/source": ep.source, "robonet/sha256": ep.sha256, "robonet/action_T": ep.action_T,
                **{f"robonet/{name}": str(meta.get(name, "")) for name in ATTRIBUTE_COLUMNS},
                "robonet/metadata": ep.metadata_json()}
        episodes.append(row)
        for name, values in (("observation.state", ep.states), ("action", ep.actions), ("timestamp", timestamp),
                             ("frame_index", frame_index), ("episode_index", np.full(T, e)), ("index", index),
                             ("task_index", np.full(T, task_index))):
            stats.add_vector(name, values)
        frames_total += T
    if not episodes:
        raise RoboNetError(f"{selection.root}: every selected trajectory failed to read; nothing to export")
    flush_data((len(episodes) - 1) // CHUNK)
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(episodes), root / EPISODES_FILE)
    pq.write_table(_tasks_table(list(tasks)), root / "meta/tasks.parquet")
    (root / "meta/stats.json").write_text(json.dumps(stats.to_json(), indent=2))
    h, w = lay.image_size
    codec = {"video.codec": "h264", "video.pix_fmt": "gbrp" if lossless else "yuv420p"}
    video = {"dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
             "info": {"video.height": h, "video.width": w, **codec, "video.is_depth_map": False,
                      "video.fps": fps, "video.channels": 3, "has_audio": False}}
    first = selection.catalog.frame.iloc[0]
    features = {
        **{_video_key(i): video for i in range(len(lay.cameras))},
        "observation.state": {"dtype": "float32", "shape": [lay.state_dim],
                              "names": _names(None, lay.state_dim, "state")},
        "action": {"dtype": "float32", "shape": [lay.action_dim],
                   "names": _names(first.get("action_space"), lay.action_dim, "action")},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        **{name: {"dtype": "int64", "shape": [1], "names": None} for name in _INT},
    }
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robots.pop() if len(robots) == 1 else "mixed",
            "total_episodes": len(episodes), "total_frames": frames_total, "total_tasks": len(tasks),
            "chunks_size": CHUNK, "data_files_size_in_mb": 100, "video_files_size_in_mb": 500, "fps": fps,
            "splits": {"train": f"0:{len(episodes)}"}, "data_path": DATA_PATH, "video_path": VIDEO_PATH,
            "features": features}
    (root / "meta/info.json").write_text(json.dumps(info, indent=2))
    return len(episodes), frames_total


# -- import ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class LeRobotImport:
    """The files written, and the episodes left out (episode, why)."""

    files: list[str]
    skipped: list[tuple[int, str]]


def _fail(path: Path, problem: str) -> RoboNetError:
    return RoboNetError(f"{path}: {problem}")


def _read_info(root: Path) -> dict:
    path = root / "meta/info.json"
    try:
        info = json.loads(path.read_text())
    except FileNotFoundError:
        raise _fail(path, "missing: not a LeRobot dataset") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise _fail(path, f"not JSON ({exc})") from None
    if not isinstance(info, dict) or not str(info.get("codebase_version", "")).startswith("v3."):
        raise _fail(path, f"codebase_version {info.get('codebase_version')!r}: only LeRobot format v3 is read")
    # Paths are built from our own templates, never from the file's text.
    for key, ours in (("data_path", DATA_PATH), ("video_path", VIDEO_PATH)):
        if info.get(key) not in (ours, None):
            raise _fail(path, f"{key} {info.get(key)!r} is not the v3.0 layout ({ours})")
    features = info.get("features")
    if not isinstance(features, dict):
        raise _fail(path, "no features")
    for name in ("observation.state", "action"):
        if name not in features:
            raise _fail(path, f"no {name!r} feature: nothing to import as states or actions")
    fps = info.get("fps")
    if not isinstance(fps, int | float) or not 0 < fps <= 1000:
        raise _fail(path, f"fps {fps!r} is not a frame rate")
    return info


def _video_keys(root: Path, info: dict) -> list[str]:
    keys = []
    for name, spec in info["features"].items():
        if isinstance(spec, dict) and spec.get("dtype") == "video":
            if not _KEY.fullmatch(name) or ".." in name:
                raise _fail(root / "meta/info.json", f"video feature name {name!r} cannot name a directory")
            keys.append(name)
        elif isinstance(spec, dict) and spec.get("dtype") == "image":
            raise _fail(root / "meta/info.json", f"{name} stores frames as images in the parquet files; "
                        "only video features are imported")
    if not keys:
        raise _fail(root / "meta/info.json", "no video feature: a RoboNet trajectory needs a camera")
    return keys


def _index(value: Any, root: Path, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= int(value) < 10**6:
        raise _fail(root / EPISODES_FILE, f"{what} {value!r} is not an index")
    return int(value)


def _decode(path: Path, start: float, count: int) -> np.ndarray:
    """``count`` frames of ``path`` from time ``start`` (seconds), RGB."""
    frames = []
    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            if start > 0:
                container.seek(int(start / stream.time_base), backward=True, stream=stream)
            for frame in container.decode(stream):
                if frame.time is not None and frame.time < start - 1e-4:
                    continue
                frames.append(frame.to_ndarray(format="rgb24"))
                if len(frames) == count:
                    break
    except (av.FFmpegError, OSError) as exc:
        raise _fail(path, f"cannot be decoded ({exc})") from None
    if len(frames) != count:
        raise _fail(path, f"holds {len(frames)} frames from {start:.3f} s; the episode has {count}")
    return np.stack(frames)


def _vectors(column: pa.ChunkedArray) -> np.ndarray:
    """(rows, D) float32 of a list column (fixed-size or not: one length per feature)."""
    flat = pc.list_flatten(column.combine_chunks()).to_numpy(zero_copy_only=False)
    return flat.reshape(len(column), -1).astype(np.float32)


def _metadata(row: dict, robot_type: str) -> tuple[dict[str, Any], int | None]:
    """The episode's RoboNet attributes and real action count: its own, where a RoboNet
    export wrote them, else what a RoboNet file must carry, filled from the dataset."""
    text = row.get("robonet/metadata")
    if isinstance(text, str):
        try:
            saved = json.loads(text)
            attrs = saved["attributes"]
            if isinstance(attrs, dict):
                return {k: (np.asarray(v) if isinstance(v, list) and v and all(isinstance(x, int | float)
                                                                                 for x in v) else v)
                        for k, v in attrs.items()}, int(saved["action_T"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            pass
    tasks = row.get("tasks") or []
    return {"robot": robot_type or "unknown", "gripper": "unknown", "camera_configuration": "unknown",
            "policy_desc": str(tasks[0]) if tasks else "", "bin_type": "none", "bin_insert": "none",
            "contains_annotation": False, "background": "unknown", "action_space": "unknown",
            "object_classes": [], "primitives": "none", "camera_type": "unknown"}, None


def import_lerobot(src: str | os.PathLike, out: str | os.PathLike, lossless: bool = False,
                   progress: bool = True) -> LeRobotImport:
    """Write each episode of the LeRobot dataset at ``src`` as ``out/episode_NNNNNN.hdf5``
    (either may be an fsspec URL; a remote dataset is downloaded to a temporary directory).

    A RoboNet export comes back with its own attributes and actions (the padding after the
    last frame dropped); any other dataset gets its robot type and task as attributes and one
    action per frame. An episode that cannot be read is reported and left out."""
    with local_input(src) as root:
        return _import(root, os.fspath(out), lossless, progress)


def _import(root: Path, out: str, lossless: bool, progress: bool) -> LeRobotImport:
    info = _read_info(root)
    keys = _video_keys(root, info)
    episodes = []
    for path in sorted(root.glob("meta/episodes/chunk-*/file-*.parquet")):
        try:
            episodes += pq.read_table(path).to_pylist()
        except (OSError, pa.ArrowException) as exc:
            raise _fail(path, f"cannot be read ({exc})") from None
    if not episodes:
        raise _fail(root / "meta/episodes", "no episodes")
    episodes.sort(key=lambda r: r.get("episode_index", -1))
    if not is_url(out):
        Path(out).mkdir(parents=True, exist_ok=True)
    data_cache: dict[tuple[int, int], pa.Table] = {}
    files, skipped = [], []
    for row in progress_bar(episodes, desc="import", unit="ep", disable=not progress):
        try:
            e = _index(row.get("episode_index"), root, "episode_index")
            chunk = _index(row.get("data/chunk_index"), root, "data/chunk_index")
            file = _index(row.get("data/file_index"), root, "data/file_index")
            if (chunk, file) not in data_cache:
                path = root / DATA_PATH.format(chunk_index=chunk, file_index=file)
                try:
                    data_cache.clear()  # episodes run in order: one data file at a time
                    data_cache[chunk, file] = pq.read_table(
                        path, columns=["observation.state", "action", "episode_index", "frame_index"])
                except (OSError, pa.ArrowException) as exc:
                    raise _fail(path, f"cannot be read ({exc})") from None
            table = data_cache[chunk, file]
            mine = table.filter(pc.equal(table["episode_index"], e))
            mine = mine.take(pc.sort_indices(mine["frame_index"]))
            T = mine.num_rows
            if T == 0:
                raise _fail(root / EPISODES_FILE, f"episode {e} has no rows in its data file")
            images = []
            for key in keys:
                vchunk = _index(row.get(f"videos/{key}/chunk_index"), root, f"{key} chunk_index")
                vfile = _index(row.get(f"videos/{key}/file_index"), root, f"{key} file_index")
                start = row.get(f"videos/{key}/from_timestamp", 0.0)
                if not isinstance(start, int | float) or not 0 <= start < 1e7:
                    raise _fail(root / EPISODES_FILE, f"episode {e}: {key} from_timestamp {start!r}")
                images.append(_decode(root / VIDEO_PATH.format(video_key=key, chunk_index=vchunk, file_index=vfile),
                                      float(start), T))
            metadata, action_T = _metadata(row, str(info.get("robot_type") or ""))
            actions = _vectors(mine["action"])
            if action_T is not None and action_T in (T - 1, T):
                actions = actions[:action_T]
            traj = Trajectory(images=images, states=_vectors(mine["observation.state"]), actions=actions,
                              metadata=metadata)
            target = f"{out.rstrip('/')}/episode_{e:06d}.hdf5"
            write(traj, target, lossless=lossless)
            files.append(target)
        except RoboNetError as exc:
            skipped.append((int(row.get("episode_index", -1)) if isinstance(row.get("episode_index"), int) else -1,
                            str(exc)))
            print(f"skipped episode {row.get('episode_index')!r}: {exc}", file=sys.stderr)
    return LeRobotImport(files, skipped)
