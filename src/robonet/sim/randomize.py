"""Per-episode dressing of a compiled scene: surfaces, lights, objects, cameras."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from robonet.sim.cameras import DRAWN_CAMERAS, NAMED_CAMERAS, CameraConfig, random_camera
from robonet.sim.names import SCENES
from robonet.sim.scene import MAX_CAMERAS, MAX_OBJECTS, N_LIGHTS, N_SURFACES, Scene

SHAPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
}
_COLOURS = {
    "red": (0.8, 0.1, 0.1), "green": (0.1, 0.65, 0.2), "blue": (0.1, 0.25, 0.85),
    "yellow": (0.9, 0.8, 0.1), "orange": (0.95, 0.45, 0.05), "purple": (0.5, 0.15, 0.7),
    "white": (0.92, 0.92, 0.9), "black": (0.06, 0.06, 0.06), "cyan": (0.1, 0.75, 0.8),
    "pink": (0.95, 0.45, 0.65),
}
_DENSITY = (300.0, 1200.0)  # kg/m^3: light wood to plastic
# Lighter objects squeezed by the stiff robosuite fingers gain energy in one 2 ms step.
_MIN_MASS = 0.02


@dataclass(frozen=True)
class ObjectSample:
    shape: str
    colour: str
    size: tuple[float, float, float]  # MuJoCo geom size for the shape
    mass: float
    xy: tuple[float, float]
    yaw: float

    @property
    def object_class(self) -> str:
        return f"{self.colour}_{self.shape}"

    def half_height(self) -> float:
        if self.shape in ("box", "ellipsoid"):
            return self.size[2]
        if self.shape == "cylinder":
            return self.size[1]
        return self.size[0]  # a sphere, or a capsule lying on its side

    def half_width(self) -> float:
        """Radius of the object's footprint on the table, about its centre."""
        return _footprint_radius(self.shape, self.size)

    def quaternion(self) -> np.ndarray:
        """Resting orientation (w, x, y, z): turned by ``yaw`` about the vertical, and a capsule
        laid on its side (standing on a round end, it toppled at the first touch and rolled)."""
        quat = np.array([np.cos(self.yaw / 2), 0, 0, np.sin(self.yaw / 2)])
        if self.shape == "capsule":
            mujoco.mju_mulQuat(quat, quat.copy(), np.array([np.sqrt(0.5), np.sqrt(0.5), 0, 0]))
        return quat


@dataclass(frozen=True)
class SceneSample:
    """Everything random about one episode's scene."""

    table_material: int
    table_rgba: tuple[float, ...]
    wall_material: int
    wall_rgba: tuple[float, ...]
    lights: tuple[tuple[np.ndarray, np.ndarray, tuple[float, float, float]], ...]  # pos, dir, rgb
    ambient: float
    headlight: float
    objects: tuple[ObjectSample, ...]
    cameras: tuple[CameraConfig, ...]

    @property
    def background(self) -> str:
        return f"sim_wall{self.wall_material}"

    @property
    def table(self) -> str:
        return f"sim_table{self.table_material}"


@dataclass
class SceneRandomization:
    """What varies between episodes and how much.

    ``cameras``: "named" draws from the 120 drawn named viewpoints, "random" makes free ones,
    or a tuple of names fixes the rig.
    """

    n_objects: tuple[int, int] = (1, 4)
    n_cams: tuple[int, int] = (1, 1)
    cameras: str | tuple[str, ...] = "named"

    def __post_init__(self) -> None:
        if not isinstance(self.cameras, str):
            unknown = [c for c in self.cameras if c not in NAMED_CAMERAS]
            if unknown:
                raise ValueError(f"unknown camera {', '.join(map(repr, unknown))} "
                                 "(see robonet.sim.cameras.NAMED_CAMERAS)")

    def sample(self, rng: np.random.Generator, workspace_low: np.ndarray,
               workspace_high: np.ndarray) -> SceneSample:
        tint = lambda: tuple(rng.uniform(0.55, 1.0, 3)) + (1.0,)  # noqa: E731
        lights = []
        for _ in range(N_LIGHTS):
            pos = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(1.2, 3)])
            aim = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.0]) - pos
            colour = rng.uniform(0.3, 0.7) * rng.uniform(0.8, 1.0, 3)  # warm to cool whites
            lights.append((pos, aim / np.linalg.norm(aim), tuple(float(c) for c in colour)))
        n_obj = int(rng.integers(self.n_objects[0], self.n_objects[1] + 1))
        return SceneSample(
            table_material=int(rng.integers(N_SURFACES)), table_rgba=tint(),
            wall_material=int(rng.integers(N_SURFACES)), wall_rgba=tint(),
            lights=tuple(lights), ambient=float(rng.uniform(0.1, 0.35)),
            headlight=float(rng.uniform(0.2, 0.45)),
            objects=place_objects(rng, min(n_obj, MAX_OBJECTS), workspace_low, workspace_high),
            cameras=self._cameras(rng),
        )

    def _cameras(self, rng: np.random.Generator) -> tuple[CameraConfig, ...]:
        if not isinstance(self.cameras, str):
            return tuple(NAMED_CAMERAS[name] for name in self.cameras)
        n = min(int(rng.integers(self.n_cams[0], self.n_cams[1] + 1)), MAX_CAMERAS)
        if self.cameras == "random":
            return tuple(random_camera(rng) for _ in range(n))
        names = rng.choice(sorted(DRAWN_CAMERAS), size=n, replace=False)
        return tuple(DRAWN_CAMERAS[str(name)] for name in names)


def place_objects(rng: np.random.Generator, n: int, low: np.ndarray,
                  high: np.ndarray) -> tuple[ObjectSample, ...]:
    """Up to ``n`` objects of random shape and size on the table between ``low`` and ``high``
    (x, y), their footprints apart (fewer where 200 draws do not fit them all)."""
    placed: list[ObjectSample] = []
    margin = 0.04
    for _ in range(200):  # rejection sampling of non-overlapping footprints
        if len(placed) == n:
            break
        shape = str(rng.choice(list(SHAPES)))
        r = float(rng.uniform(0.015, 0.035))
        size = {"box": (r, float(rng.uniform(0.015, 0.035)), float(rng.uniform(0.015, 0.035))),
                "cylinder": (r, float(rng.uniform(0.015, 0.04)), 0.0),
                "sphere": (r, 0.0, 0.0),
                "capsule": (r, float(rng.uniform(0.01, 0.03)), 0.0),
                # The shortest half-axis upright: on a longer one an ellipsoid falls over by itself.
                "ellipsoid": tuple(sorted((r, float(rng.uniform(0.015, 0.035)), float(rng.uniform(0.015, 0.03))),
                                          reverse=True))
                }[shape]
        xy = (float(rng.uniform(low[0] + margin, high[0] - margin)),
              float(rng.uniform(low[1] + margin, high[1] - margin)))
        width = _footprint_radius(shape, size)
        if any(np.hypot(xy[0] - o.xy[0], xy[1] - o.xy[1]) < max(0.09, width + o.half_width() + 0.01) for o in placed):
            continue
        mass = max(_volume(shape, size) * float(rng.uniform(*_DENSITY)), _MIN_MASS)
        placed.append(ObjectSample(shape=shape, colour=str(rng.choice(list(_COLOURS))),
                                   size=size, mass=mass,
                                   xy=xy, yaw=float(rng.uniform(-np.pi, np.pi))))
    return tuple(placed)


def _volume(shape: str, size: tuple[float, float, float]) -> float:
    r, a, b = size
    return {"box": 8 * r * a * b, "cylinder": 2 * np.pi * r * r * a,
            "sphere": 4 / 3 * np.pi * r**3,
            "capsule": 2 * np.pi * r * r * a + 4 / 3 * np.pi * r**3, "ellipsoid": 4 / 3 * np.pi * r * a * b}[shape]


def _footprint_radius(shape: str, size: tuple[float, float, float]) -> float:
    """Horizontal reach from the centre of an object at rest (a capsule lying on its side)."""
    r, a, _ = size
    return {"box": float(np.hypot(r, a)), "capsule": r + a, "ellipsoid": max(r, a)}.get(shape, r)


def _bounding_radius(shape: str, size: tuple[float, float, float]) -> float:
    if shape == "box":
        return float(np.linalg.norm(size))
    if shape == "cylinder":
        return float(np.hypot(size[0], size[1]))
    if shape == "capsule":
        return size[0] + size[1]
    if shape == "ellipsoid":
        return max(size)
    return size[0]


def _half_extents(obj: ObjectSample) -> np.ndarray:
    r, a, b = obj.size
    return np.array({"box": (r, a, b), "cylinder": (r, r, a), "sphere": (r, r, r),
                     "capsule": (r, r, r + a), "ellipsoid": (r, a, b)}[obj.shape])


def apply(scene: Scene, data: mujoco.MjData, sample: SceneSample) -> None:
    """Dress ``scene.model`` with ``sample`` and put the objects at their start poses.

    Unused object slots are parked off the table, weightless and without contacts.
    ``data`` is reset, then holds the objects' poses with the robot at home.
    """
    model = scene.model
    _dress(scene, sample)
    # The solver scales constraints by each body's inverse weight, computed from the
    # masses at compile time; stale after new masses, it lets grasped objects blow up.
    mujoco.mj_setConst(model, data)
    mujoco.mj_resetData(model, data)
    data.qpos[:] = scene.home_qpos
    for slot in range(MAX_OBJECTS):
        adr = scene.object_qpos[slot]
        if slot >= len(sample.objects):
            data.qpos[adr:adr + 7] = (5 + slot, 0, -0.5, 1, 0, 0, 0)
            continue
        obj = sample.objects[slot]
        data.qpos[adr:adr + 7] = (*obj.xy, obj.half_height() + 0.002, *obj.quaternion())


def _dress(scene: Scene, sample: SceneSample) -> None:
    model = scene.model
    model.geom_matid[scene.table_geom] = scene.surface_materials[sample.table_material]
    model.geom_rgba[scene.table_geom] = sample.table_rgba
    for i, geom in enumerate(scene.wall_geoms):
        material = (sample.wall_material + i) % N_SURFACES
        model.geom_matid[geom] = scene.surface_materials[material]
        model.geom_rgba[geom] = sample.wall_rgba
    for light, (pos, direction, colour) in zip(scene.lights, sample.lights, strict=True):
        model.light_pos[light] = pos
        model.light_dir[light] = direction
        model.light_diffuse[light] = colour
        model.light_specular[light] = 0.1
    model.vis.headlight.ambient[:] = sample.ambient
    model.vis.headlight.diffuse[:] = sample.headlight
    for slot in range(MAX_OBJECTS):
        body, geom = scene.object_bodies[slot], scene.object_geoms[slot]
        if slot >= len(sample.objects):
            model.geom_contype[geom] = model.geom_conaffinity[geom] = 0
            model.geom_rgba[geom, 3] = 0.0
            model.body_gravcomp[body] = 1.0
            continue
        obj = sample.objects[slot]
        model.geom_type[geom] = SHAPES[obj.shape]
        model.geom_size[geom] = obj.size
        model.geom_rbound[geom] = _bounding_radius(obj.shape, obj.size)
        half = _half_extents(obj)
        model.geom_aabb[geom] = np.concatenate([np.zeros(3), half])
        model.geom_rgba[geom] = (*_COLOURS[obj.colour], 1.0)
        model.geom_contype[geom] = model.geom_conaffinity[geom] = 1
        model.body_gravcomp[body] = 0.0
        model.body_mass[body] = obj.mass
        # Inertia of the bounding box: close enough for pushing and grasping.
        model.body_inertia[body] = obj.mass / 3 * (half[[1, 0, 0]] ** 2 + half[[2, 2, 1]] ** 2)
    for slot, camera in zip(scene.cameras, sample.cameras, strict=False):
        model.cam_pos[slot] = camera.position()
        model.cam_quat[slot] = camera.quaternion()
        model.cam_fovy[slot] = camera.fovy


@dataclass
class PlainScene(SceneRandomization):
    """Every episode dressed alike: the surfaces, tints and lights of the one draw seeded by
    ``look_seed``; ``n_objects`` distractors (none by default) and the cameras drawn as usual.
    With every trajectory in a new scene, a few hundred trajectories are a few hundred scenes
    to find the gripper in; the reaching lab uses this one."""

    n_objects: tuple[int, int] = (0, 0)
    look_seed: int = 3  # a light grey table under soft light: the black WidowX and the red Sawyer stand out

    def sample(self, rng: np.random.Generator, workspace_low: np.ndarray,
               workspace_high: np.ndarray) -> SceneSample:
        look = SceneRandomization(n_objects=(0, 0)).sample(np.random.default_rng(self.look_seed),
                                                           workspace_low, workspace_high)
        n = int(rng.integers(self.n_objects[0], self.n_objects[1] + 1))
        return replace(look, objects=place_objects(rng, n, workspace_low, workspace_high),
                       cameras=self._cameras(rng))


def scene_randomization(scene: str, cameras: str | Sequence[str] = "named",
                        n_cams: tuple[int, int] = (1, 1)) -> SceneRandomization:
    """A lab's randomisation by name: ``"random"`` (everything varies per episode) or ``"plain"``
    (:class:`PlainScene`), filmed by ``cameras`` ("named", "random", or fixed camera names;
    ``n_cams`` per episode where they are drawn)."""
    cameras = cameras if isinstance(cameras, str) else tuple(cameras)
    if scene == "plain":
        return PlainScene(n_cams=n_cams, cameras=cameras)
    if scene == "random":
        return SceneRandomization(n_cams=n_cams, cameras=cameras)
    raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
