"""Where a catalog lives beside its data: Parquet files in ``<root>/.robonet/``.

Writes are atomic (temporary file, then rename) on local paths and on fsspec URLs.
"""

from __future__ import annotations

import io
import os
from datetime import datetime

import fsspec
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from robonet.format.exceptions import RoboNetError

STORE_DIR = ".robonet"


def store_path(root: str, name: str) -> str:
    return f"{root.rstrip('/')}/{STORE_DIR}/{name}"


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
    fs, path = fsspec.core.url_to_fs(store_path(root, name))
    fs.makedirs(os.path.dirname(path), exist_ok=True)
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(_arrow_safe(frame), preserve_index=True), buf)
    tmp = f"{path}.tmp-{os.getpid()}"
    fs.pipe_file(tmp, buf.getvalue())
    fs.mv(tmp, path)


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
    url = "://" in root
    fs, base = fsspec.core.url_to_fs(root)
    base = base.rstrip("/")
    if not fs.exists(base):
        raise RoboNetError(f"{root}: no such folder")
    if not fs.isdir(base):
        raise RoboNetError(f"{root}: not a folder (give the folder that holds the .hdf5 trajectories)")
    found: dict[str, tuple[str, int, float]] = {}
    for name, info in fs.find(base, detail=True).items():
        if not name.endswith((".hdf5", ".h5")) or f"/{STORE_DIR}/" in name:
            continue
        key = name[len(base) + 1 :]
        path = fs.unstrip_protocol(name) if url else name
        found[key] = (path, int(info.get("size") or 0), _mtime(info))
    return dict(sorted(found.items()))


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
