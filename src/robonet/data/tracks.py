"""Where the tool and the objects are in every frame, for files that carry the truth.

Simulated trajectories store each frame's camera projection matrices (``env/camera_matrices``,
(T, ncam, 3, 4), pixel centres at +0.5 of the recorded size), the tool's pose
(``env/eef_pose``, (T, 7)) and the objects' poses (``env/object_poses``, (T, nobj, 7)), and
since pushing data version 4 whether each camera sees each object's centre
(``env/object_visible``, (T, ncam, nobj)). Projected, they are pixel tracks: training can ask
the video model to carry a designated pixel where the world carried it, the quantity the
planner relies on. Real RoboNet files have no such arrays; their points are simply marked
untracked.
"""

from __future__ import annotations

import h5py
import numpy as np

from robonet.format.exceptions import FormatError
from robonet.format.hdf5 import TrajectoryFile
from robonet.projection import pixel_rc, resized

POINTS = 4  # the tool, then up to three objects


def _array(f: TrajectoryFile, name: str, shape: tuple[int | None, ...]) -> np.ndarray | None:
    """``env/<name>`` when present, read by the file's own (size-checked) reader once its
    declared shape is the expected one."""
    ds = f.h5["env"].get(name)
    if ds is None:
        return None
    if not isinstance(ds, h5py.Dataset) or ds.ndim != len(shape) or any(
            want is not None and have != want for have, want in zip(ds.shape, shape, strict=True)):
        raise FormatError(f.path, f"env/{name} has shape {getattr(ds, 'shape', None)}, expected {shape}")
    return f.env_array(name)


def pixel_tracks(f: TrajectoryFile, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray] | None:
    """``(tracks, valid)`` of a file: (T, ncam, POINTS, 2) float32 (row, col) at image ``size``
    (H, W), and (T, ncam, POINTS) bool, false for a point that is absent, behind the camera,
    outside the frame, or (where the file says) hidden behind something else: an object's
    centre behind the arm projects onto the arm, whose pixels move with the arm, and a model
    told to carry them with the object is taught two motions for one pixel. None when the
    file has no annotations; a :class:`FormatError` naming the file when they are malformed."""
    t, ncam = f.T, f.ncam
    matrices = _array(f, "camera_matrices", (t, ncam, 3, 4))
    tool = _array(f, "eef_pose", (t, 7))
    objects = _array(f, "object_poses", (t, None, 7))
    if matrices is None or tool is None:
        return None
    seen = None if objects is None else _array(f, "object_visible", (t, ncam, objects.shape[1]))
    world = np.zeros((t, POINTS, 3))
    present = np.zeros(POINTS, bool)
    world[:, 0], present[0] = tool[:, :3], True
    shown = np.ones((t, ncam, POINTS), bool)
    if objects is not None:
        k = min(objects.shape[1], POINTS - 1)
        world[:, 1 : 1 + k], present[1 : 1 + k] = objects[:, :k, :3], True
        if seen is not None:
            shown[:, :, 1 : 1 + k] = seen[:, :, :k].astype(bool)
    tracks = np.zeros((t, ncam, POINTS, 2), np.float32)
    valid = np.zeros((t, ncam, POINTS), bool)
    height, width = size
    for cam in range(ncam):
        matrix = resized(matrices[:, cam], f.frame_shape(cam)[:2], size)
        rc = pixel_rc(matrix[:, None], world)  # (T, POINTS, 2), NaN behind the camera
        rows, cols = rc[..., 0], rc[..., 1]
        tracks[:, cam] = rc
        valid[:, cam] = (present & shown[:, cam] & np.isfinite(rows) & np.isfinite(cols)
                         & (rows >= 0) & (rows <= height - 1) & (cols >= 0) & (cols <= width - 1))
    tracks[~valid] = 0.0
    return tracks, valid


# The tool's height over its lowest reach at which its footprint's "low" channel falls to 1/e:
# the objects' centres stand 0.4-3 cm above that reach, so a tool 4 cm up still grazes the taller ones.
LOW_HEIGHT_M = 0.04


def footprints(matrix: np.ndarray, positions: np.ndarray, low_z: float) -> np.ndarray:
    """(..., 3) float32 (row, col, lowness) of tool ``positions`` (..., 3), world metres.

    The (row, col) is where the point straight below the tool at its lowest reach ``low_z``
    projects through ``matrix`` (3x4, already at the image size, pixel centres at +0.5): the
    table spot the tool would touch if lowered, which a camera seeing the tool raised draws
    elsewhere. ``lowness`` is exp(-height above ``low_z`` / :data:`LOW_HEIGHT_M`), 1 at the
    lowest reach. A point behind the camera gets lowness 0 (and row, col 0)."""
    positions = np.asarray(positions, np.float64)
    ground = np.concatenate([positions[..., :2], np.full_like(positions[..., :1], low_z)], axis=-1)
    rc = pixel_rc(matrix, ground)
    ahead = np.isfinite(rc).all(axis=-1)
    lowness = np.exp(-np.clip(positions[..., 2] - low_z, 0.0, None) / LOW_HEIGHT_M)
    out = np.concatenate([rc, lowness[..., None]], axis=-1)
    out[~ahead] = 0.0
    return out.astype(np.float32)


# The columns of a planner's commanded footprint (robonet.control.footprints): where the tool
# would touch the table, how low it is (footprints), and which way its fingers lie in the frame
# (headings). The video model reads the first three, the object model all four.
FOOTPRINT_COLUMNS = ("row", "col", "lowness", "heading")

# How far along the tool's yaw axis the second point of its heading is projected: short, so the
# heading is the image's direction at the tool, long enough that a pixel's rounding does not matter.
HEADING_ARM_M = 0.03


def headings(matrix: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(...,) float32 image angle, atan2(d col, d row) in radians, of the tool's yaw axis at
    ``poses`` (..., 4) (x, y, z metres, yaw radians) through ``matrix`` (3x4): which way a
    gripper's fingers lie in the frame. A two-finger tool is not round, so where it passes the
    object decides too little of a push without it (docs/models.md, round 22). 0 where either
    point is behind the camera."""
    poses = np.asarray(poses, np.float64)
    yaw = poses[..., 3]
    ahead = poses[..., :3] + HEADING_ARM_M * np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=-1)
    delta = pixel_rc(matrix, ahead) - pixel_rc(matrix, poses[..., :3])
    angle = np.arctan2(delta[..., 1], delta[..., 0])
    return np.where(np.isfinite(angle), angle, 0.0).astype(np.float32)


def commanded_positions(start: np.ndarray, actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(..., T + 1, D) commanded tool poses from ``start`` (..., D) and Cartesian ``actions``
    (..., T, >= D): each step adds its delta and clips into the bounds (``low``/``high``, the
    first D of x, y, z, yaw), as :meth:`robonet.collect.Robot.step` does; recorded actions are
    already clipped, so on a file this only sums them."""
    actions = np.asarray(actions, np.float64)
    dims = np.shape(start)[-1]
    position = np.broadcast_to(np.clip(np.asarray(start, np.float64), low, high), (*actions.shape[:-2], dims))
    out = [position]
    for k in range(actions.shape[-2]):
        position = np.clip(position + actions[..., k, :dims], low, high)
        out.append(position)
    return np.stack(out, axis=-2)


def tool_footprints(f: TrajectoryFile, size: tuple[int, int]) -> np.ndarray | None:
    """(T, ncam, 3) :func:`footprints` of the commanded tool at every frame of a file, at image
    ``size`` (H, W); None when the file has no camera matrices or tool pose (real RoboNet
    files). The command is the first recorded pose plus the executed actions: what a planner
    can compute for actions it has not taken yet, so a model trained on it is given at
    planning time exactly what it learned from."""
    t, ncam = f.T, f.ncam
    matrices = _array(f, "camera_matrices", (t, ncam, 3, 4))
    tool = _array(f, "eef_pose", (t, 7))
    low, high = _array(f, "low_bound", (t, 5)), _array(f, "high_bound", (t, 5))
    if matrices is None or tool is None or low is None or high is None:
        return None
    actions = f.actions
    if actions.ndim != 2 or actions.shape[0] != t - 1 or actions.shape[1] < 3:
        raise FormatError(f.path, f"policy/actions has shape {actions.shape}, expected ({t - 1}, >= 3)")
    commanded = commanded_positions(tool[0, :3], actions, low[0, :3], high[0, :3])
    out = np.zeros((t, ncam, 3), np.float32)
    for cam in range(ncam):
        out[:, cam] = footprints(resized(matrices[:, cam], f.frame_shape(cam)[:2], size), commanded,
                                 float(low[0, 2]))
    return out
