"""A procedural top-down pushing world: real RoboNet files in milliseconds, without MuJoCo.

A round end effector moves by Cartesian deltas over a coloured table and pushes square
objects it touches; a camera looks straight down. It writes complete, valid trajectories
(every mandatory metadata attribute, bounds, qpos, autograsp gripper) and serves the tests,
the benchmarks and the demo where a physics simulator would be slower than needed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonet.format.trajectory import Trajectory
from robonet.format.writer import write
from robonet.progress import progress_bar

ROBOTS = ("sawyer", "panda", "kuka", "widowx", "baxter")
LOW = np.array([-0.2, -0.25, 0.0, -np.pi, -1.0])
HIGH = np.array([0.2, 0.25, 0.2, np.pi, 1.0])


@dataclass
class SyntheticConfig:
    T: int = 31
    height: int = 96
    width: int = 128
    ncam: int = 1
    n_objects: int = 2
    action_std: tuple[float, float, float, float] = (0.035, 0.035, 0.08, np.pi / 18)


@dataclass
class Episode:
    """A trajectory with the ground truth a file does not hold: where the end effector is in
    each camera's image, ``ee_pixels`` (ncam, T, 2) as (x, y), and its drawn radius (T,) px."""

    trajectory: Trajectory
    ee_pixels: np.ndarray
    ee_radius: np.ndarray


def _pixel(p: np.ndarray, cam_shift: np.ndarray, h: int, w: int) -> tuple[float, float]:
    """(row, column) of workspace point ``p``: x (forward) runs down the image, y across;
    each camera is shifted a little."""
    u = (p[1] - LOW[1]) / (HIGH[1] - LOW[1]) * (w - 1) + cam_shift[1]
    v = (p[0] - LOW[0]) / (HIGH[0] - LOW[0]) * (h - 1) + cam_shift[0]
    return v, u


def _radius(ee: np.ndarray) -> float:
    return 4 + 6 * ee[2] / HIGH[2]  # higher looks bigger: a cue for z


def _render(ee: np.ndarray, objects: np.ndarray, colours: np.ndarray, table: np.ndarray,
            cam_shift: np.ndarray, h: int, w: int) -> np.ndarray:
    ys, xs = np.mgrid[0:h, 0:w]
    image = np.broadcast_to(table, (h, w, 3)).astype(np.float32).copy()
    image += 12 * np.sin(xs / 7.0)[..., None]  # table texture, so motion is visible everywhere
    for obj, colour in zip(objects, colours, strict=True):
        v, u = _pixel(obj, cam_shift, h, w)
        half = 0.035 / (HIGH[0] - LOW[0]) * h
        image[(np.abs(ys - v) < half) & (np.abs(xs - u) < half)] = colour
    v, u = _pixel(ee, cam_shift, h, w)
    image[(ys - v) ** 2 + (xs - u) ** 2 < _radius(ee) ** 2] = (40, 40, 40)
    return np.clip(image, 0, 255).astype(np.uint8)


def make_trajectory(seed: int, robot: str | None = None, config: SyntheticConfig | None = None) -> Trajectory:
    """One random-exploration trajectory in the pushing world, fully determined by ``seed``."""
    return simulate(seed, robot, config).trajectory


def simulate(seed: int, robot: str | None = None, config: SyntheticConfig | None = None) -> Episode:
    """:func:`make_trajectory` with the end effector's true image track beside it."""
    cfg = config or SyntheticConfig()
    rng = np.random.default_rng(seed)
    robot = robot or ROBOTS[seed % len(ROBOTS)]
    table = rng.uniform(120, 220, 3)
    colours = rng.uniform(0, 255, (cfg.n_objects, 3))
    objects = rng.uniform(LOW[:2] * 0.7, HIGH[:2] * 0.7, (cfg.n_objects, 2))
    cam_shifts = rng.normal(0, 3, (cfg.ncam, 2))
    ee = np.array([0.0, 0.0, 0.1, 0.0, -1.0])
    actions = np.clip(rng.normal(0, cfg.action_std, (cfg.T - 1, 4)), -0.1, 0.1)
    states, images = [], [[] for _ in range(cfg.ncam)]
    pixels = np.zeros((cfg.ncam, cfg.T, 2))
    for t in range(cfg.T):
        states.append(ee.copy())
        for cam in range(cfg.ncam):
            pixels[cam, t] = _pixel(ee, cam_shifts[cam], cfg.height, cfg.width)[::-1]
            images[cam].append(_render(ee, objects, colours, table, cam_shifts[cam], cfg.height, cfg.width))
        if t == cfg.T - 1:
            break
        previous = ee[:2].copy()
        ee[:4] = np.clip(ee[:4] + actions[t], LOW[:4], HIGH[:4])
        ee[4] = HIGH[4] if ee[2] < 0.03 else LOW[4]  # autograsp: close when low
        for obj in objects:
            gap = obj - ee[:2]
            dist = np.linalg.norm(gap)
            if ee[2] < 0.08 and dist < 0.05:  # pushed out of the end effector's way
                obj += gap / max(dist, 1e-6) * (0.05 - dist) + 0.5 * (ee[:2] - previous)
        objects = np.clip(objects, LOW[:2], HIGH[:2])
    states = np.array(states)
    norm = states.copy()
    norm[:, :3] = (states[:, :3] - LOW[:3]) / (HIGH[:3] - LOW[:3])
    metadata = {
        "camera_configuration": f"synthetic_top_{cfg.ncam}",
        "policy_desc": f"random policy, gaussian noise: std={list(np.round(cfg.action_std, 4))}",
        "bin_type": "table",
        "bin_insert": "none",
        "contains_annotation": False,
        "robot": robot,
        "gripper": "default",
        "background": "synthetic",
        "action_space": "x,y,z,theta",
        "object_classes": ["blocks"],
        "primitives": "autograsp",
        "camera_type": "synthetic",
        "environment_size": HIGH - LOW,
        "low_bound": LOW.copy(),
        "high_bound": HIGH.copy(),
        "term_t": cfg.T - 2,
    }
    trajectory = Trajectory(
        images=[np.stack(frames) for frames in images],
        states=norm,
        actions=actions,
        metadata=metadata,
        qpos=states[:, :4].copy(),
        qvel=np.gradient(states[:, :4], axis=0),
        finger_sensors=(states[:, 4] > 0).astype(np.float64),
        low_bound=np.tile(LOW, (cfg.T, 1)),
        high_bound=np.tile(HIGH, (cfg.T, 1)),
        misc={"traj_ok": True},
    )
    return Episode(trajectory, pixels, np.array([_radius(x) for x in states]))


def write_dataset(
    out_dir: str | os.PathLike,
    n: int,
    seed: int = 0,
    robots: tuple[str, ...] = ROBOTS,
    config: SyntheticConfig | None = None,
    progress: bool = True,
) -> list[Path]:
    """Write ``n`` trajectories, robots taken in turn, as ``<out_dir>/<robot>/traj<i>.hdf5``."""
    out = Path(out_dir)
    paths = []
    for i in progress_bar(range(n), desc="synthetic", unit="traj", disable=not progress):
        robot = robots[i % len(robots)]
        path = out / robot / f"traj{seed + i}.hdf5"
        write(make_trajectory(seed + i, robot, config), path)
        paths.append(path)
    return paths
