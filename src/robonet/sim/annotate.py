"""Ground-truth labels: camera projection matrices and objects' pixel boxes."""

from __future__ import annotations

import mujoco
import numpy as np

from robonet.projection import project

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


# Surface samples dense enough that a projected sphere's box is within 1% of its size.
_SPHERE = _fibonacci_sphere(200)
_ANGLES = np.linspace(0, 2 * np.pi, 48, endpoint=False)
_CIRCLE = np.stack([np.cos(_ANGLES), np.sin(_ANGLES), np.zeros_like(_ANGLES)], axis=1)


def surface_points(geom_type: int, size: np.ndarray) -> np.ndarray | None:
    """Points on a primitive's surface in its geom frame; None for meshes and planes."""
    r, a, b = size
    if geom_type == mujoco.mjtGeom.mjGEOM_SPHERE:
        return _SPHERE * r
    if geom_type == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return _SPHERE * size
    if geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return np.concatenate([_CIRCLE * r + [0, 0, a], _CIRCLE * r - [0, 0, a]])
    if geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE:
        cap = _SPHERE * r
        return np.concatenate([cap + [0, 0, a], cap - [0, 0, a]])
    if geom_type == mujoco.mjtGeom.mjGEOM_BOX:
        return _CORNERS * size
    return None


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


# The geom groups the renderer draws (MuJoCo's default: 0-2). Robots' collision meshes are in
# group 3: not in the image, so they hide nothing.
RENDERED_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)


def visible(model: mujoco.MjModel, data: mujoco.MjData, cam: int, body: int, point: np.ndarray) -> bool:
    """Whether the first drawn surface on camera ``cam``'s ray to ``point`` belongs to ``body``:
    a point inside an object shows in the image only when nothing (the arm) stands in front."""
    eye = data.cam_xpos[cam]
    hit = np.array([-1], dtype=np.int32)
    mujoco.mj_ray(model, data, eye, point - eye, RENDERED_GROUPS, 1, -1, hit)
    return bool(hit[0] >= 0 and int(model.geom_bodyid[hit[0]]) == body)


def bounding_boxes(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray,
                   matrix: np.ndarray, height: int, width: int) -> np.ndarray:
    """(n, 2, 2) integer boxes [[row_min, col_min], [row_max, col_max]] around each geom's
    projected surface, clipped to the image: (row, column) corners, the order in which the
    original RoboNet loader reads ``env/bbox_annotations``."""
    boxes = np.zeros((len(geoms), 2, 2), dtype=np.int64)
    for i, geom in enumerate(geoms):
        local = surface_points(model.geom_type[geom], model.geom_size[geom])
        if local is None:
            aabb = model.geom_aabb[geom]
            local = aabb[:3] + _CORNERS * aabb[3:]
        world = data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T
        pixels = project(matrix, world)
        lo = np.floor(pixels.min(axis=0))
        hi = np.ceil(pixels.max(axis=0))
        limit = np.array([width - 1, height - 1])
        boxes[i] = np.stack([np.clip(lo, 0, limit), np.clip(hi, 0, limit)])[:, ::-1]  # (x, y) -> (row, col)
    return boxes
