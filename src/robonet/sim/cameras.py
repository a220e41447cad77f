"""Camera viewpoints around the workspace: a seeded named set, placed views and free random ones.

RoboNet had 113 distinct viewpoints; ``DRAWN_CAMERAS`` holds 120 fixed ones, drawn once
from a fixed seed so that a name means the same viewpoint in every run and release.
``PLACED_CAMERAS`` are views set by hand for a purpose; ``NAMED_CAMERAS`` holds both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_NAMED = 120
_NAMED_SEED = 113


@dataclass(frozen=True)
class CameraConfig:
    """A viewpoint looking at ``lookat`` (table-centred metres) from a sphere around it.

    ``azimuth`` is in degrees around z, 0 being in front of the robot looking back at it;
    ``elevation`` is the downward tilt in degrees; ``fovy`` the vertical field of view.
    """

    name: str
    azimuth: float
    elevation: float
    distance: float
    lookat: tuple[float, float, float]
    fovy: float

    def position(self) -> np.ndarray:
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        offset = self.distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az),
                                           np.sin(el)])
        return np.asarray(self.lookat) + offset

    def quaternion(self) -> np.ndarray:
        """MuJoCo camera orientation (w, x, y, z): -z looks at ``lookat``, y is up."""
        forward = np.asarray(self.lookat) - self.position()
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return _mat2quat(np.stack([right, up, -forward], axis=1))


def _mat2quat(m: np.ndarray) -> np.ndarray:
    w = np.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    return np.array([w, x, y, z])


def random_camera(rng: np.random.Generator, name: str = "random") -> CameraConfig:
    """A viewpoint from the front and sides of the table (never from behind the robot)."""
    return CameraConfig(
        name=name,
        azimuth=float(rng.uniform(-135, 135)),
        elevation=float(rng.uniform(20, 65)),
        distance=float(rng.uniform(0.8, 1.4)),
        lookat=(float(rng.uniform(-0.08, 0.08)), float(rng.uniform(-0.08, 0.08)),
                float(rng.uniform(0.0, 0.1))),
        fovy=float(rng.uniform(40, 60)),
    )


def _named() -> dict[str, CameraConfig]:
    rng = np.random.default_rng(_NAMED_SEED)
    cameras = (random_camera(rng, f"sim{i:03d}") for i in range(N_NAMED))
    return {c.name: c for c in cameras}


DRAWN_CAMERAS: dict[str, CameraConfig] = _named()

# The drawn views see the whole table from about a metre, so at a video model's 48x64 an
# object is 2-4 px wide and a 12 cm push moves it ~5 px. This one frames the workspace
# (+-0.2 m) from the front right, above the gripper's reach: objects and pushes get about
# twice the pixels, and the arm's hand still leaves the table in front of it in view.
PLACED_CAMERAS: dict[str, CameraConfig] = {
    "workspace-close": CameraConfig("workspace-close", azimuth=-35.0, elevation=50.0, distance=0.8,
                                    lookat=(0.0, 0.0, 0.02), fovy=38.0),
    # From almost overhead, the arms reaching in from the top or left edge. At workspace-close's 50
    # degrees a hand 10 cm above the table lands 7-10 cm further along it in the image, so an
    # arm passing 6-8 cm from an object overlaps it, and the video model dragged still objects
    # with such passes (docs/models.md, round 14). At 80 degrees that offset is under 3 cm,
    # and a 12 cm push spans 11-13 px at 48x64 instead of 9-10.
    "workspace-top": CameraConfig("workspace-top", azimuth=0.0, elevation=80.0, distance=0.75,
                                  lookat=(0.0, 0.0, 0.02), fovy=38.0),
}


def workspace_view(azimuth: float, elevation: float) -> CameraConfig:
    """workspace-top's framing (distance, look-at, field of view) from another direction."""
    top = PLACED_CAMERAS["workspace-top"]
    return CameraConfig(f"workspace-az{azimuth:.0f}-el{elevation:.0f}", float(azimuth), float(elevation),
                        top.distance, top.lookat, top.fovy)


# Round workspace-top, for the pushing viewpoint experiments (robonet.experiments.suite trains on the
# first four and holds out the three): from the front and the sides, as the drawn views are, steep enough (70-78
# degrees) that a hand above the table lands within a few cm of it in the image, as at
# workspace-top; and the same azimuths 20 degrees lower (50-58), where a camera turned round the
# table also changes how the table is foreshortened and how far a raised hand lands from its
# footprint, as the drawn views do.
ROUND_TOP_TRAIN = ((45, 75), (-45, 75), (90, 70), (-90, 70))  # (azimuth, elevation): the views trained on
ROUND_TOP_HELDOUT = ((20, 72), (-30, 78), (65, 74))  # between them, held out
ROUND_TOP_LOWER = 20  # degrees: the lower ring's elevations below those
ROUND_TOP_LOWERINGS = (0, ROUND_TOP_LOWER)


def round_top_views(views: tuple[tuple[float, float], ...], lower: float) -> tuple[str, ...]:
    """The names of ``views`` (azimuth, elevation) round workspace-top, ``lower`` degrees lower."""
    return tuple(workspace_view(a, e - lower).name for a, e in views)


PLACED_CAMERAS.update({c.name: c for c in (workspace_view(a, e - lower) for lower in ROUND_TOP_LOWERINGS
                                           for a, e in (*ROUND_TOP_TRAIN, *ROUND_TOP_HELDOUT))})

NAMED_CAMERAS: dict[str, CameraConfig] = {**DRAWN_CAMERAS, **PLACED_CAMERAS}
