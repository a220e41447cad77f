"""Pushing (object relocation) in the simulated lab: seeded scenes, goals, and ground-truth scoring.

A task is one robot, one scene seed and one named camera. The scene holds a single object;
its goal lies ``goal_distance`` away on the table, inside the workspace. The designated
pixel is the object's centre in the image and the goal pixel the projected goal, so the
task can be posed to a planner that sees only images, and scored from the simulator.
Policies see the frames at the planner's size, as (3, h, w) float tensors in [0, 1].

Its goal is an object position on the table a fixed distance away; the reaching task's
(:mod:`robonet.control.tasks.reach`) is an end-effector pose anywhere in the workspace,
shown as an image. The two draw their goals differently because they are different goals.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from robonet.collect import GRIPPER_OPEN
from robonet.control.execute import step_autograsp
from robonet.control.policies.base import Choice
from robonet.control.tasks.base import TaskScene
from robonet.media import draw_points
from robonet.projection import pixel_rc
from robonet.sim.annotate import camera_matrix, visible
from robonet.sim.cameras import DRAWN_CAMERAS
from robonet.sim.env import SimConfig, SimRobot
from robonet.sim.randomize import SceneRandomization
from robonet.sim.scene import Scene

# Top-down-ish viewpoints: at low elevations a push along the view axis barely moves a pixel.
MIN_ELEVATION = 40.0
_MARGIN = 0.04  # metres kept between a goal and the workspace edge
_START_OFFSET = 0.08  # metres from the object to the tool's start
_START_HEIGHT = 0.3  # of the workspace's z range: below the object tops, above autograsp's closing
_APPROACH_STEPS, _APPROACH_SPEED = 6, 0.05
_START_TRIES = 50
_STILL_M = 0.005  # an approach that moved the object further than this is drawn again, if another may not
GOAL, OBJECT, BELIEF, PLAN = (40, 220, 40), (40, 120, 255), (255, 40, 40), (255, 220, 0)  # GIF colours
_GIF_SCALE = 2


@dataclass(frozen=True)
class PushTask:
    """Push the scene's object ``goal_distance`` metres to a goal; success within ``radius``."""

    robot: str
    index: int
    seed: int = 0
    goal_distance: float = 0.12
    radius: float = 0.05
    camera: str | None = None  # a named camera instead of the one drawn for the task
    # Start where the camera sees the object's centre. A designated pixel is where a user sees
    # the object; from a start with the arm in front of it the pixel lies on the arm, and no
    # image model can tell the object's motion from the arm's (9 of the 30 benchmark tasks
    # started so before this rule; docs/models.md, round 5).
    visible_start: bool = True

    @property
    def name(self) -> str:
        return f"{self.robot}-{self.index:02d}"

    def rng(self, *stream: int) -> np.random.Generator:
        """The task's random stream (scene, camera, goal, start); ``stream`` numbers others
        derived from the same task, independent of it."""
        return np.random.default_rng([self.seed, zlib.crc32(self.robot.encode()), self.index, *stream])


def push_tasks(robots: Sequence[str], per_robot: int, seed: int = 0, cameras: Sequence[str | None] = (None,),
               **kwargs: float | bool) -> list[PushTask]:
    """``per_robot`` seeded tasks per robot, task i seen by ``cameras[i mod len(cameras)]``
    (None: the camera drawn for the task)."""
    return [PushTask(robot, i, seed, camera=cameras[i % len(cameras)], **kwargs)
            for robot in robots for i in range(per_robot)]


def task_camera(rng: np.random.Generator) -> str:
    names = sorted(n for n, c in DRAWN_CAMERAS.items() if c.elevation >= MIN_ELEVATION)
    return str(rng.choice(names))


class PushScene(TaskScene):
    """A task's live simulation: the arm, its one object, the goal, and views of them.

    ``image_size`` is what the camera renders (the data's size); ``plan_size`` the size the
    planner works at (the video model's), where the designated and goal pixels live. Its
    GIF frames show the goal (green), the object (blue), the policy's belief (red) and its
    planned track (yellow).
    """

    def __init__(self, task: PushTask, image_size: tuple[int, int] = (96, 128),
                 plan_size: tuple[int, int] = (48, 64), scene: Scene | None = None):
        """``scene``: the robot's compiled MuJoCo scene, to reuse one across many tasks."""
        self.task, self.image_size, self.plan_size = task, tuple(image_size), tuple(plan_size)
        self.name, self.radius = task.name, task.radius
        self.rng = np.random.default_rng([task.seed, task.index, 7])
        rng = task.rng()
        drawn = task_camera(rng)  # drawn even when overridden: the goal and start stay the task's
        camera = task.camera or drawn
        self.robot = SimRobot(SimConfig(robot=task.robot, image_size=self.image_size,
                                        randomization=SceneRandomization(n_objects=(1, 1), cameras=(camera,))),
                              scene=scene)
        self.robot.reset(rng)
        self.camera_name = camera
        self.body = int(self.robot.scene.object_bodies[0])
        self._approach(rng)
        self.goal = self._goal(rng)  # from where the object is when the episode starts
        cam = int(self.robot.scene.cameras[0])
        self.matrix = camera_matrix(self.robot.model, self.robot.data, cam, *self.plan_size)

    def _goal(self, rng: np.random.Generator) -> np.ndarray:
        low, high = self.robot.bounds.low[:2] + _MARGIN, self.robot.bounds.high[:2] - _MARGIN
        start = self.object_position()
        for _ in range(1000):
            angle = rng.uniform(-np.pi, np.pi)
            xy = start[:2] + self.task.goal_distance * np.array([np.cos(angle), np.sin(angle)])
            if np.all(xy >= low) and np.all(xy <= high):
                return np.array([xy[0], xy[1], start[2]])
        raise ValueError(f"{self.task.name}: no goal {self.task.goal_distance} m away fits the workspace")

    def _approach(self, rng: np.random.Generator) -> None:
        """Bring the tool to a seeded start beside the object, low over the table: the task
        measures pushing, not searching the table for the object. With the task's
        ``visible_start``, a start that hides the object is drawn again. So is one whose
        approach moved the object, as long as another may not: where every approach touches
        it (a tall object beside the WidowX's low arm), the first that left it in view and on
        the workspace is kept."""
        robot, low, high = self.robot, self.robot.bounds.low, self.robot.bounds.high
        height = low[2] + _START_HEIGHT * (high[2] - low[2])
        before, placed, touched = robot.get_state(), self.object_position(), None
        for _ in range(_START_TRIES):
            angle = rng.uniform(-np.pi, np.pi)
            xy = np.clip(self.object_position()[:2] + _START_OFFSET * np.array([np.cos(angle), np.sin(angle)]),
                         low[:2], high[:2])
            for target in ([*xy, robot.commanded_pose[2]], [*xy, height]):
                for _ in range(_APPROACH_STEPS):
                    delta = np.clip(np.asarray(target) - robot.commanded_pose[:3], -_APPROACH_SPEED,
                                    _APPROACH_SPEED)
                    robot.step(np.array([*delta, 0.0, GRIPPER_OPEN]))
            now = self.object_position()
            if not self.task.visible_start or self.object_visible():
                if np.linalg.norm(now[:2] - placed[:2]) < _STILL_M:
                    return
                if touched is None and np.all(now[:2] >= low[:2]) and np.all(now[:2] <= high[:2]):
                    touched = robot.get_state()
            robot.set_state(before)
        if touched is None:
            raise ValueError(f"{self.task.name}: no start in {_START_TRIES} tries leaves the object in view")
        robot.set_state(touched)

    def object_visible(self) -> bool:
        """Whether the first surface on the camera's ray to the object's centre is the object's."""
        return visible(self.robot.model, self.robot.data, int(self.robot.scene.cameras[0]), self.body,
                       self.object_position())

    def object_position(self) -> np.ndarray:
        return self.robot.data.xpos[self.body].copy()

    def object_half_width(self) -> float:
        """Radius of the task object's footprint on the table (a lying capsule is long)."""
        return self.robot.sample.objects[0].half_width()  # the object ``body`` is, slot 0

    def distance(self) -> float:
        """Object-to-goal distance on the table, metres."""
        return float(np.linalg.norm(self.object_position()[:2] - self.goal[:2]))

    def object_pixel(self) -> np.ndarray:
        """(1, 2) (row, col) of the object's centre at ``plan_size``."""
        return pixel_rc(self.matrix, self.object_position()[None])

    def goal_pixel(self) -> np.ndarray:
        return pixel_rc(self.matrix, self.goal[None])

    def frame(self) -> np.ndarray:
        """The camera's (H, W, 3) uint8 view at ``image_size``."""
        return self.robot.images()[0]

    def policy_frame(self, frame: np.ndarray) -> torch.Tensor:
        """(3, h, w) float in [0, 1] at ``plan_size``: the area filter the data loader shrinks with."""
        image = torch.from_numpy(frame).permute(2, 0, 1).float().div_(255)[None]
        return F.interpolate(image, size=self.plan_size, mode="area")[0]

    def start(self) -> tuple[list[torch.Tensor], list[np.ndarray], list[np.ndarray]]:
        """One still step first, so that every policy has two context frames."""
        first, before = self.frame(), self.robot.state()
        still = self.step(np.zeros(4), 0)
        return [self.policy_frame(first), self.observe()], [still], [before, self.robot.state()]

    def step(self, action: np.ndarray, t: int) -> np.ndarray:
        """The Cartesian part of ``action``, the gripper left to autograsp as in the data."""
        return step_autograsp(self.robot, action, t)

    def view(self, choice: Choice | None) -> np.ndarray:
        """The frame enlarged, with the goal, the object's true centre, the policy's belief of
        it and its planned track (plan-size pixels mapped onto the frame)."""
        frame = self.last_frame()
        big = frame.repeat(_GIF_SCALE, axis=0).repeat(_GIF_SCALE, axis=1)
        scale = np.array(frame.shape[:2]) * _GIF_SCALE / np.array(self.plan_size)
        to_frame = lambda rc: (np.asarray(rc).reshape(-1, 2) + 0.5) * scale  # noqa: E731
        if choice is not None and choice.track is not None:
            big = draw_points(big, to_frame(choice.track), PLAN, radius=1)
        big = draw_points(big, to_frame(self.goal_pixel()), GOAL, radius=4)
        big = draw_points(big, to_frame(self.object_pixel()), OBJECT, radius=3)
        if choice is not None and choice.belief is not None:
            big = draw_points(big, to_frame(choice.belief), BELIEF, radius=1)
        return big

    def close(self) -> None:
        self.robot.close()
