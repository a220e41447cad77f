"""What a video model foresees of a plan its planner makes, beside what the world does with it.

Visual foresight plans on imagined videos; this puts one of them next to the real one. The
learned planner acts on a task for a few decisions, as in an episode; its model's rollout of
the whole plan it then chooses is compared, frame by frame, with the simulator executing the
same actions open-loop: a GIF (the real frames left, the predicted right, the object's true centre blue
and the model's designated pixel yellow in both) and the designated pixel's error at every step.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from robonet.control.policies.base import Observation
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import LEARNED
from robonet.control.tasks.push import OBJECT, PLAN, PushScene, PushTask
from robonet.errors import ConfigError
from robonet.media import draw_points, grid_video, save_frames
from robonet.models.pixel_maps import expected_pixels

_SCALE = 4  # plan-size frames are 48x64: enlarged to be seen


@dataclass
class Foresight:
    task: str
    start_px: np.ndarray  # (2,) the object's centre when the plan starts, plan-size pixels
    true_px: np.ndarray  # (T, 2) ... after each planned action
    predicted_px: np.ndarray  # (T, 2) where the model's designated pixel went
    gif: str

    @property
    def error_px(self) -> np.ndarray:
        return np.linalg.norm(self.predicted_px - self.true_px, axis=1)


def _shown(frames: torch.Tensor, points: np.ndarray) -> np.ndarray:
    """(T, 3, h, w) frames in [0, 1] as enlarged uint8 images with ``points`` (T, K, 2) drawn,
    each in its colour (the object's true centre, then the model's pixel)."""
    images = (frames.float().clamp(0, 1).permute(0, 2, 3, 1).numpy() * 255).astype(np.uint8)
    images = images.repeat(_SCALE, axis=1).repeat(_SCALE, axis=2)
    out = []
    for image, marks in zip(images, points, strict=True):
        for mark, colour in zip(marks, (OBJECT, PLAN), strict=True):
            image = draw_points(image, (mark[None] + 0.5) * _SCALE, colour, radius=3)
        out.append(image)
    return np.stack(out)


def foresee(task: PushTask, spec: PushPolicySpec, gif: str | os.PathLike, after: int = 0) -> Foresight:
    """The plan of ``spec``'s learned planner on ``task`` after it has acted ``after`` times
    (closed loop, as in an episode): imagined against executed. At the start the plans mostly
    bring the tool to the object; a few decisions in, they push it."""
    scene = PushScene(task)
    try:
        if spec.policy not in LEARNED:
            raise ConfigError(f"foresight needs a learned planner, got {spec.policy!r}")
        policy = spec.build(scene)  # a PixelPlanner, as every learned policy is
        frames, actions, states = scene.start()
        obs = Observation(frames, actions, 1, scene, scene.rng, states)
        for t in range(1, after + 1):
            obs.t = t
            executed = scene.step(policy.act(obs).action, t)
            obs.record(executed, scene.observe(), scene.robot.state())
        obs.t = after + 1
        context = policy.context(obs)
        start = scene.object_pixel()[0]
        plan = policy.act(obs).plan
        rollout = policy.mpc.rollout(plan[None], *context)
        if rollout.frames is None:
            raise ConfigError(f"{spec.ckpt}: an object model predicts no frames; foresight needs a video model")
        real, true = [], []
        for t, action in enumerate(plan, start=after + 1):
            scene.step(action, t)
            real.append(scene.observe())
            true.append(scene.object_pixel()[0])
    finally:
        scene.close()
    predicted = expected_pixels(rollout.maps[0, :, 0].float()).numpy()
    true_px = np.stack(true)
    marks = np.stack([true_px, predicted], axis=1)
    clip = grid_video([[_shown(torch.stack(real), marks), _shown(rollout.frames[0], marks)]])
    return Foresight(task.name, start, true_px, predicted, str(save_frames(clip, Path(gif), fps=2)))
