"""Filtering the collection's catalog for the browse page, the JSON listing and downloads.

Filter values are only ever compared for equality with catalog cells, never evaluated
as a query expression, so a value like ``x' or 1=1 --`` is just a robot nobody has.
"""

from __future__ import annotations

import io
import shutil
import zipfile
from collections import Counter
from collections.abc import Mapping
from typing import Any, BinaryIO

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from robonet.catalog import store
from robonet.catalog.catalog import Catalog
from robonet.hub.storage import COLLECTION, Storage

# Filter name -> catalog column. ``object_class`` matches one entry of the list column.
FILTERS = {
    "robot": "robot",
    "gripper": "gripper",
    "camera_configuration": "camera_configuration",
    "background": "background",
    "object_class": "object_classes",
}


def select(catalog: Catalog, filters: Mapping[str, str]) -> Catalog:
    """The rows matching every given filter (empty values are ignored)."""
    frame = catalog.frame
    if not len(frame):
        return catalog
    for name, value in filters.items():
        if not value or name not in FILTERS:
            continue
        if name == "object_class":
            catalog = catalog.select_objects(value)
        elif FILTERS[name] in frame.columns:
            catalog = catalog[(catalog.frame[FILTERS[name]].astype(str) == value).to_numpy()]
        else:
            catalog = catalog[np.zeros(len(catalog), bool)]
    return catalog


def facets(catalog: Catalog) -> dict[str, list[tuple[str, int]]]:
    """For each filter, its values in the catalog and how many trajectories have each."""
    frame = catalog.frame
    out: dict[str, list[tuple[str, int]]] = {}
    for name, column in FILTERS.items():
        if not len(frame) or column not in frame.columns:
            out[name] = []
            continue
        if name == "object_class":
            counts = Counter(v for cell in frame[column] for v in _as_list(cell))
        else:
            counts = Counter(frame[column].astype(str))
        out[name] = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    return out


def _as_list(cell: Any) -> list[str]:
    if cell is None or isinstance(cell, float):
        return []
    values = [cell] if isinstance(cell, str | bytes) else list(cell)
    return [v.decode() if isinstance(v, bytes) else str(v) for v in values]


def rows(catalog: Catalog, start: int = 0, limit: int = 100) -> list[dict[str, Any]]:
    """Plain-JSON summaries of ``limit`` rows from ``start``."""
    frame = catalog.frame.iloc[start:start + limit]
    out = []
    for row in frame.itertuples(index=False):
        r = row._asdict()
        out.append({
            "sha256": r.get("sha256"),
            "robot": r.get("robot"),
            "gripper": r.get("gripper"),
            "camera_configuration": r.get("camera_configuration"),
            "background": r.get("background"),
            "object_classes": _as_list(r.get("object_classes")),
            "ncam": _int(r.get("ncam")),
            "T": _int(r.get("state_T")),
            "frame_dim": [int(v) for v in r["frame_dim"]] if r.get("frame_dim") is not None else None,
        })
    return out


def _int(value: Any) -> int | None:
    return None if value is None or pd.isna(value) else int(value)


def write_archive(catalog: Catalog, storage: Storage, out: BinaryIO) -> None:
    """A zip of the catalog's files (``<sha>.hdf5``) and its rows as ``catalog.parquet``,
    written to ``out`` one file at a time (a large subset never sits in memory)."""
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
        for sha in catalog.frame.get("sha256", pd.Series(dtype=str)):
            with storage.open(Storage.key(COLLECTION, sha)) as src, zf.open(f"{sha}.hdf5", "w") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)
        table = io.BytesIO()
        # The hub's paths mean nothing inside the archive; the catalog's own Arrow coercion
        # keeps mixed-type metadata columns writable.
        frame = catalog.frame.drop(columns=["path", "mtime"], errors="ignore")
        pq.write_table(pa.Table.from_pandas(store._arrow_safe(frame), preserve_index=True), table)
        zf.writestr("catalog.parquet", table.getvalue())
