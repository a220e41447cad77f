"""Where a catalog lives: Parquet files in the collection's index folder.

The index folder is ``<root>/.robonet/`` beside the data, unless ``ROBONET_INDEX_DIR`` names
a folder for all indexes, or the collection is a local folder this user cannot write (a
shared, read-only collection): then a folder of its own under the user's cache
(``$XDG_CACHE_HOME/robonet/index``, by default ``~/.cache/robonet/index``). Writes are
atomic (temporary file, then rename) on local paths and on fsspec URLs.
"""

from __future__ import annotations

import hashlib
import io
import os
from datetime import datetime
from pathlib import Path

import fsspec
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from robonet.atomic import is_url, write_bytes
from robonet.errors import RoboNetError
from robonet.format.hdf5 import find_files

STORE_DIR = ".robonet"
INDEX_ENV = "ROBONET_INDEX_DIR"


def user_cache_dir() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "robonet"


def _away(base: Path, root: str) -> str:
    """A collection's own folder under ``base``: its name, then a hash of where it is."""
    where = root if is_url(root) else os.path.abspath(root)
    name = os.path.basename(where.rstrip("/")) or "root"
    return str(base / f"{name}-{hashlib.sha256(where.encode()).hexdigest()[:12]}")


def index_dir(root: str) -> str:
    """The folder holding ``root``'s catalog, tags, statistics and frame caches."""
    root = os.fspath(root)
    if os.environ.get(INDEX_ENV):
        return _away(Path(os.environ[INDEX_ENV]), root)
    beside = f"{root.rstrip('/')}/{STORE_DIR}"
    if is_url(root):
        return beside
    here = Path(beside)
    writable = os.access(here, os.W_OK) if here.exists() else os.access(root, os.W_OK) or not os.path.exists(root)
    return beside if writable else _away(user_cache_dir() / "index", root)


def store_path(root: str, name: str) -> str:
    return f"{index_dir(root)}/{name}"


def _arrow_safe(frame: pd.DataFrame) -> pd.DataFrame:
    """Columns whose values mix types Arrow cannot hold in one column become strings."""
    frame = frame.copy()
    for column in frame.columns:
        if frame[column].dtype != object:
            continue
        try:
            pa.array(frame[column], from_pandas=True)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            frame[column] = frame[column].map(lambda v: v if v is None else str(v))
    return frame


def write_table(root: str, name: str, frame: pd.DataFrame) -> None:
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(_arrow_safe(frame), preserve_index=True), buf)
    write_bytes(store_path(root, name), buf.getvalue())


def read_table(root: str, name: str) -> pd.DataFrame | None:
    fs, path = fsspec.core.url_to_fs(store_path(root, name))
    if not fs.exists(path):
        return None
    with fs.open(path, "rb") as f:
        frame = pq.read_table(f).to_pandas()
    for column in frame.columns:
        if frame[column].dtype == object:
            frame[column] = frame[column].map(_from_arrow)
    return frame


def _from_arrow(value: object) -> object:
    # Arrow gives lists back as arrays; lists of strings read more naturally as lists.
    if isinstance(value, np.ndarray) and value.dtype == object:
        return value.tolist()
    return value


def list_files(root: str) -> dict[str, tuple[str, int, float]]:
    """{key: (path, size, mtime)} for every trajectory file below ``root``.

    The key is the path relative to ``root`` with '/' separators: stable when the
    collection moves, and unique, unlike bare file names.
    """
    fs, base = fsspec.core.url_to_fs(root)
    if not fs.exists(base):
        raise RoboNetError(f"{root}: no such folder")
    if not fs.isdir(base):
        raise RoboNetError(f"{root}: not a folder (give the folder that holds the .hdf5 trajectories)")
    return {key: (path, int(info.get("size") or 0), _mtime(info)) for key, path, info in find_files(root)}


def _mtime(info: dict) -> float:
    for field in ("mtime", "LastModified", "last_modified", "updated", "created"):
        value = info.get(field)
        if value is None:
            continue
        if isinstance(value, datetime):
            return value.timestamp()
        if isinstance(value, str):
            return pd.Timestamp(value).timestamp()
        return float(value)
    return 0.0
