"""One catalog row per trajectory file: the original RoboNet metadata columns, plus file facts.

Columns (docs/format.md): ``file_version``, ``sha256``, ``sdim``, ``state_T``, ``adim``,
``action_T``, ``ncam``, ``frame_dim`` (H, W of cam0), ``img_T``, ``img_encoding``,
``image_format``, every ``misc/`` key, every ``metadata`` attribute, ``low_bound`` and
``high_bound`` from ``env/`` when the metadata lacks them; then ``path``, ``size``, ``mtime``.
"""

from __future__ import annotations

import hashlib
import io
from typing import Any

import numpy as np

from robonet.format.exceptions import FormatError
from robonet.format.hdf5 import TrajectoryFile, open_binary

DERIVED_COLUMNS = (
    "file_version",
    "sha256",
    "sdim",
    "state_T",
    "adim",
    "action_T",
    "ncam",
    "frame_dim",
    "img_T",
    "img_encoding",
    "image_format",
)
FILE_COLUMNS = ("path", "size", "mtime")
RESERVED_COLUMNS = frozenset((*DERIVED_COLUMNS, *FILE_COLUMNS))


def file_row(path: str) -> dict[str, Any]:
    """Read one file once (hash and metadata from the same bytes) and return its catalog row.

    Every camera's stream is opened and its frame count checked against its ``T`` attribute,
    so a file whose video is garbage or truncated is reported here, not in the middle of a
    training run. Raises :class:`FormatError` naming the file and the problem.
    """
    with open_binary(path) as f:
        data = f.read()
    with TrajectoryFile(io.BytesIO(data)) as traj:
        traj.path = path
        row: dict[str, Any] = {
            "file_version": traj.file_version,
            "sha256": hashlib.sha256(data).hexdigest(),
            "sdim": int(traj.h5["env/state"].shape[1]),
            "state_T": int(traj.h5["env/state"].shape[0]),
            "adim": int(traj.h5["policy/actions"].shape[1]),
            "action_T": int(traj.h5["policy/actions"].shape[0]),
            "ncam": traj.ncam,
            "img_encoding": traj.cam_encoding,
        }
        if traj.ncam:
            row["frame_dim"] = np.asarray(traj.frame_shape(0)[:2], np.int64)
            row["img_T"] = traj.n_frames(0)
            row["image_format"] = traj.image_format(0)
            for cam in range(traj.ncam):
                traj.check_frame_count(cam)
        # A value read from the file never takes the place of one computed here (the hash is
        # what the hub's storage keys are made of).
        for where, values in (("misc", traj.misc), ("metadata", traj.metadata)):
            for key, value in values.items():
                if key in row or key in RESERVED_COLUMNS:
                    raise FormatError(path, f"{where} {key!r} clashes with a derived column")
                row[key] = value
        for bound in ("low_bound", "high_bound"):
            if bound not in row:
                value = traj.env_array(bound)
                if value is not None and len(value):
                    row[bound] = np.asarray(value[0], np.float64)
        if "object_classes" in row and isinstance(row["object_classes"], str):
            row["object_classes"] = [row["object_classes"]]
    row["size"] = len(data)
    return row
