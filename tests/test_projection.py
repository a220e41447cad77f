"""The one world-to-pixel projection: centres, array coordinates, points behind the camera,
broadcasting over frames and cameras, and resized images."""

from __future__ import annotations

import numpy as np

from robonet.projection import pixel_rc, project, resized

H, W, F = 48, 64, 50.0


def _camera(height: float) -> np.ndarray:
    """A camera ``height`` m above the origin looking straight down, x right, y down (in pixels:
    centres at +0.5, so the optical axis meets the image at (W/2, H/2))."""
    intrinsic = np.array([[F, 0, W / 2], [0, F, H / 2], [0, 0, 1]])
    # World x to the image's right, world y to its bottom, depth = height - z.
    extrinsic = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, height]], float)
    return intrinsic @ extrinsic


def test_points_land_where_the_pinhole_puts_them_and_behind_the_camera_nowhere():
    m = _camera(1.0)
    points = np.array([[0, 0, 0], [0.1, 0, 0], [0, -0.2, 0.5], [0, 0, 2.0]])
    xy = project(m, points)
    np.testing.assert_allclose(xy[:3], [[W / 2, H / 2], [W / 2 + 5, H / 2], [W / 2, H / 2 - 20]])
    assert np.isnan(xy[3]).all()  # above the camera: behind it
    rc = pixel_rc(m, points)
    np.testing.assert_allclose(rc[:3], xy[:3, ::-1] - 0.5)  # array index i covers [i, i + 1)
    assert np.isnan(rc[3]).all()


def test_matrices_and_points_broadcast_over_frames_and_cameras():
    rng = np.random.default_rng(0)
    matrices = np.stack([np.stack([_camera(h) for h in (1.0, 2.0)]) for _ in range(3)])  # (T=3, C=2, 3, 4)
    points = rng.uniform(-0.2, 0.2, (3, 4, 3))  # (T, P, 3)
    together = pixel_rc(matrices[:, :, None], points[:, None])  # (T, C, P, 2)
    assert together.shape == (3, 2, 4, 2)
    for t in range(3):
        for c in range(2):
            np.testing.assert_allclose(together[t, c], pixel_rc(matrices[t, c], points[t]))


def test_a_resized_matrix_keeps_a_point_on_the_same_place_of_the_image():
    m = _camera(1.0)
    points = np.array([[0, 0, 0], [0.3, 0.2, 0.0]])
    big = project(resized(m, (H, W), (96, 128)), points)
    np.testing.assert_allclose(big, project(m, points) * 2)
    # Edges stay edges: the image's corner (0, 0) in x, y is a corner at any size.
    corner = np.array([[-W / 2 / F, -H / 2 / F, 0.0]])
    np.testing.assert_allclose(project(resized(m, (H, W), (24, 40)), corner), [[0.0, 0.0]], atol=1e-12)
