"""Goal-image reaching in the simulated lab: seeded tasks and their scenes.

A task is a seeded scene, a start pose and a goal pose of the end effector. The goal image
is rendered by driving the arm to the goal pose and back (the start state is restored
exactly, objects included), so it shows the gripper at a pose the arm really reaches. An
episode succeeds when the end effector ends within ``radius`` of the goal position.
Policies see the frames as (H, W, 3) uint8 at the config's image size.

The reaching lab's scenes are ``"plain"`` by default (:class:`robonet.sim.randomize.PlainScene`): one fixed
dressing of the table (surfaces, tints, lights) and no distractor objects, in the training
data and the tasks alike; ``"random"`` is the collection's full per-episode randomisation.
With randomised scenes each trajectory is a new scene, so a few hundred trajectories are a
few hundred scenes to find the gripper in; the benchmark's results are for the plain lab.

Its goal is an end-effector pose anywhere in the workspace; the pushing task's
(:mod:`robonet.control.tasks.push`) is an object position on the table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robonet.collect.robot import GRIPPER_OPEN
from robonet.control.policies.base import Choice
from robonet.control.tasks.base import TaskScene
from robonet.errors import ConfigError, require_positive
from robonet.sim import SimConfig, SimRobot
from robonet.sim.env import RobotCache
from robonet.sim.randomize import scene_randomization

# The views of the benchmark: five named cameras spread over the front of the table to
# train on, and one between them (azimuth 16 degrees, nearer and wider than its neighbours)
# that training never sees.
TRAIN_CAMERAS = ("sim081", "sim008", "sim103", "sim013", "sim060")
HELDOUT_CAMERA = "sim050"


@dataclass(frozen=True)
class ReachConfig:
    """Episode settings. ``max_step`` caps the xyz move of each step (metres, Euclidean) for
    the oracle and the model alike; ``context_std`` is the spread of the small random
    actions of the ``context_steps`` that open every model episode; ``random_std`` that of
    the random-action baseline (the exploration policy's xy and z spreads)."""

    steps: int = 15
    radius: float = 0.05
    min_distance: float = 0.08
    max_step: float = 0.05
    context_steps: int = 2
    context_std: float = 0.01
    random_std: tuple[float, float, float] = (0.035, 0.035, 0.08)
    image_size: tuple[int, int] = (48, 64)
    scene: str = "plain"

    def __post_init__(self) -> None:
        require_positive({"steps": self.steps, "radius": self.radius, "max_step": self.max_step})


@dataclass(frozen=True)
class ReachTask:
    """Reach from a seeded start to a seeded goal with ``robot`` seen from named camera ``camera``."""

    robot: str
    camera: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.robot}-{self.seed}"


def make_tasks(robots: Sequence[str], n: int, cameras: Sequence[str], seed: int = 0) -> list[ReachTask]:
    """``n`` seeded tasks per robot, cycling over ``cameras``."""
    if n < 1 or not cameras:
        raise ConfigError(f"tasks need at least one per robot and a camera, got {n} and {list(cameras)}")
    return [ReachTask(robot, cameras[i % len(cameras)], seed * 100_000 + r * 1000 + i)
            for r, robot in enumerate(robots) for i in range(n)]


def cap_step(delta: np.ndarray, max_step: float) -> np.ndarray:
    """``delta`` shortened to ``max_step`` (Euclidean) if it is longer."""
    norm = float(np.linalg.norm(delta))
    return delta if norm <= max_step else delta * (max_step / norm)


def open_command(xyz: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    """The 5-D command of a Cartesian move with the gripper open (reaching never grasps)."""
    return np.array([*xyz, yaw, GRIPPER_OPEN])


def _goal(rng: np.random.Generator, sim: SimRobot, start: np.ndarray, min_distance: float) -> np.ndarray:
    """A goal position in the part of the workspace that resets use, ``min_distance`` or more away."""
    low, high = sim.bounds.low[:3], sim.bounds.high[:3]
    span = high - low
    for _ in range(1000):
        goal = low + span * rng.uniform([0.2, 0.2, 0.4], [0.8, 0.8, 0.9])
        if np.linalg.norm(goal - start[:3]) >= min_distance:
            return goal
    raise ValueError(f"no goal {min_distance} m away from {start[:3]} in the workspace of {sim.config.robot}")


class ReachScene(TaskScene):
    """A reaching task set up on ``robot``: reset to the task's start, with the reached goal
    pose and its image. Every policy sees the same task and the same random stream."""

    def __init__(self, task: ReachTask, robot: SimRobot, config: ReachConfig):
        self.task, self.robot, self.config = task, robot, config
        self.name, self.camera_name, self.radius = task.name, task.camera, config.radius
        self.rng = np.random.default_rng([task.seed, 7])
        robot.reset(self.rng)
        start_state, start = robot.get_state(), robot.tool_pose()
        goal = _goal(self.rng, robot, start, config.min_distance)
        for _ in range(40):  # drive there the way a policy would, at twice the step cap
            delta = goal - robot.commanded_pose[:3]
            if np.linalg.norm(delta) < 1e-4:
                break
            robot.step(open_command(cap_step(delta, 2 * config.max_step)))
        for _ in range(3):  # settle: the goal image shows the arm at rest
            robot.step(open_command(np.zeros(3)))
        self.goal_pose, self.goal_image = robot.tool_pose(), self.frame()
        robot.set_state(start_state)

    def start(self) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
        return [self.observe()], [], [self.robot.state()]

    def step(self, action: np.ndarray, t: int) -> np.ndarray:
        return self.robot.step(action)

    def frame(self) -> np.ndarray:
        return self.robot.images()[0]

    def distance(self) -> float:
        """The end effector's distance to the goal position, metres."""
        return float(np.linalg.norm(self.robot.tool_pose()[:3] - self.goal_pose[:3]))

    def view(self, choice: Choice | None) -> np.ndarray:
        """The current frame beside the goal image."""
        from robonet.media import grid_video

        return grid_video([[self.last_frame()[None], self.goal_image[None]]])[0]

    def close(self) -> None:
        """Nothing of its own: the robot belongs to the cache that :func:`open_scene` took it from."""


def open_scene(robots: RobotCache, task: ReachTask, config: ReachConfig) -> ReachScene:
    """The task's scene on the cache's robot for its (robot, camera), built on first use."""
    robot = robots.get((task.robot, task.camera, config.image_size, config.scene), lambda: SimConfig(
        robot=task.robot, image_size=config.image_size,
        randomization=scene_randomization(config.scene, (task.camera,))))
    return ReachScene(task, robot, config)
