"""Ground-truth labels: camera projection matrices and objects' pixel boxes."""

from __future__ import annotations

import mujoco
import numpy as np

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def camera_matrix(model: mujoco.MjModel, data: mujoco.MjData, cam: int, height: int,
                  width: int) -> np.ndarray:
    """The 3x4 matrix taking homogeneous world points to homogeneous pixels (x right,
    y down, pixel centres at +0.5)."""
    f = 0.5 * height / np.tan(np.radians(model.cam_fovy[cam]) / 2)
    rot = data.cam_xmat[cam].reshape(3, 3)
    extrinsic = np.concatenate([rot.T, -rot.T @ data.cam_xpos[cam][:, None]], axis=1)
    # MuJoCo cameras look down their -z axis with y up.
    intrinsic = np.array([[f, 0, -width / 2], [0, -f, -height / 2], [0, 0, -1]])
    return intrinsic @ extrinsic


def project(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixel (x, y) of world points (N, 3)."""
    hom = matrix @ np.concatenate([points, np.ones((len(points), 1))], axis=1).T
    return (hom[:2] / hom[2]).T


def bounding_boxes(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray,
                   matrix: np.ndarray, height: int, width: int) -> np.ndarray:
    """(n, 2, 2) integer boxes [[x_min, y_min], [x_max, y_max]] of each geom's projected
    bounding box, clipped to the image."""
    boxes = np.zeros((len(geoms), 2, 2), dtype=np.int64)
    for i, geom in enumerate(geoms):
        aabb = model.geom_aabb[geom]
        local = aabb[:3] + _CORNERS * aabb[3:]
        world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
        pixels = project(matrix, world)
        lo = np.floor(pixels.min(axis=0))
        hi = np.ceil(pixels.max(axis=0))
        limit = np.array([width - 1, height - 1])
        boxes[i] = np.stack([np.clip(lo, 0, limit), np.clip(hi, 0, limit)])
    return boxes
