"""World points to image pixels through 3x4 camera matrices: the one projection that the
annotations' boxes, the pixel tracks, the tool footprints and the planner's designated pixels
share.

A matrix takes homogeneous world points to homogeneous pixels, x right and y down, with pixel
centres at +0.5 (as :func:`robonet.sim.annotate.camera_matrix` builds them and the simulated
files store them in ``env/camera_matrices``).
"""

from __future__ import annotations

import numpy as np

# Nearer the camera's plane than this (in the matrix's depth units), a point has no pixel.
_MIN_DEPTH = 1e-9


def project(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(..., 2) pixel (x, y) of world ``points`` (..., 3) through ``matrix`` (..., 3, 4), the
    leading dimensions broadcast; NaN for a point at or behind the camera."""
    points = np.asarray(points, np.float64)
    hom = np.einsum("...ij,...j->...i", np.asarray(matrix, np.float64),
                    np.concatenate([points, np.ones_like(points[..., :1])], axis=-1))
    depth = hom[..., 2:]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(depth > _MIN_DEPTH, hom[..., :2] / depth, np.nan)


def pixel_rc(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(..., 2) (row, col) of world ``points`` as array coordinates: index i covers [i, i + 1),
    so a pixel's centre is at i (the matrix's +0.5, shifted); NaN at or behind the camera."""
    return project(matrix, points)[..., ::-1] - 0.5


def resized(matrix: np.ndarray, native: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """``matrix`` (..., 3, 4) for images of ``native`` (H, W) re-made for ``size`` (H, W): the
    same point lands on the same place of the resized image."""
    scale = np.diag([size[1] / native[1], size[0] / native[0], 1.0])
    return scale @ np.asarray(matrix, np.float64)
