"""One pushing episode: reset the task's scene, let an agent act, score from the simulator."""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robonet.control.agents import AgentSpec, Choice
from robonet.control.execute import step_autograsp
from robonet.control.pushing import PushScene, PushTask
from robonet.media import draw_points, save_gif

GOAL, OBJECT, BELIEF, PLAN = (40, 220, 40), (40, 120, 255), (255, 40, 40), (255, 220, 0)
_GIF_SCALE = 2


@dataclass
class EpisodeResult:
    task: str
    robot: str
    camera: str
    policy: str
    initial_distance: float  # metres, object centre to goal on the table
    final_distance: float
    success: bool
    replan_seconds: float  # median time the agent took to choose an action
    steps: int
    gif: str | None = None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _overlay(frame: np.ndarray, scene: PushScene, choice: Choice | None) -> np.ndarray:
    """The frame enlarged, with the goal, the object's true centre, the agent's belief of it
    and its planned track (plan-size pixels mapped onto the frame)."""
    big = frame.repeat(_GIF_SCALE, axis=0).repeat(_GIF_SCALE, axis=1)
    scale = np.array(frame.shape[:2]) * _GIF_SCALE / np.array(scene.plan_size)
    to_frame = lambda rc: (np.asarray(rc).reshape(-1, 2) + 0.5) * scale  # noqa: E731
    if choice is not None and choice.track is not None:
        big = draw_points(big, to_frame(choice.track), PLAN, radius=1)
    big = draw_points(big, to_frame(scene.goal_pixel()), GOAL, radius=4)
    big = draw_points(big, to_frame(scene.object_pixel()), OBJECT, radius=3)
    if choice is not None and choice.belief is not None:
        big = draw_points(big, to_frame(choice.belief), BELIEF, radius=1)
    return big


def start_still(scene: PushScene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The camera's frame, one still step (so that every agent has two context frames), the
    frame after it and the still action as executed."""
    first = scene.frame()
    still = step_autograsp(scene.robot, np.zeros(4), 0)
    return first, scene.frame(), still


def run_push_episode(task: PushTask, spec: AgentSpec, steps: int = 15, image_size: tuple[int, int] = (96, 128),
                     plan_size: tuple[int, int] = (48, 64), gif: str | os.PathLike | None = None) -> EpisodeResult:
    """``steps`` agent actions after one still step (which gives every agent two context
    frames). The GIF shows the goal (green), the object (blue), the agent's belief (red)
    and its planned track (yellow)."""
    scene = PushScene(task, image_size, plan_size)
    try:
        agent = spec.build(scene)
        initial = scene.distance()
        first, frame, still = start_still(scene)
        # Overlays only for a GIF: drawing on every frame is work no one looks at otherwise.
        shown = [] if gif is None else [_overlay(first, scene, None)]
        frames, actions = [scene.planner_frame(first), scene.planner_frame(frame)], [still]
        seconds = []
        for t in range(1, steps + 1):
            began = time.perf_counter()
            choice = agent.act(scene, frames, actions, t)
            seconds.append(time.perf_counter() - began)
            if gif is not None:
                shown.append(_overlay(frame, scene, choice))
            actions.append(step_autograsp(scene.robot, choice.action, t))
            frame = scene.frame()
            frames.append(scene.planner_frame(frame))
        final = scene.distance()
        path = None
        if gif is not None:
            shown.append(_overlay(frame, scene, None))
            path = str(save_gif(np.stack(shown), Path(gif), fps=4))
        return EpisodeResult(task.name, task.robot, scene.camera_name, spec.policy, initial, final,
                             final <= task.radius, float(np.median(seconds)), steps, path)
    finally:
        scene.close()
