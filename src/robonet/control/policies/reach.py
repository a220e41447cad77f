"""The reaching task's policies: random actions (the floor), a straight line from the true
pose (the ceiling), and the inverse-model controller, which sees only frames and the goal image."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from robonet.control.policies.base import Choice, Observation, Policy
from robonet.control.tasks.reach import ReachConfig, cap_step, open_command
from robonet.models.inverse import InverseModel


class RandomReacher(Policy):
    """Gaussian xyz deltas with the exploration policy's spreads: the floor to beat."""

    name = "random"

    def __init__(self, config: ReachConfig):
        self.std = np.asarray(config.random_std)

    def act(self, obs: Observation) -> Choice:
        return Choice(open_command(obs.rng.normal(0.0, self.std)))


class StraightReacher(Policy):
    """A scripted straight line to the goal from the true pose, ``max_step`` per step: the ceiling."""

    name = "oracle"

    def __init__(self, config: ReachConfig):
        self.max_step = config.max_step

    def act(self, obs: Observation) -> Choice:
        scene = obs.scene
        return Choice(open_command(cap_step(scene.goal_pose[:3] - scene.robot.tool_pose()[:3], self.max_step)))


class InverseController(Policy):
    """The closed-loop controller: ``context_steps`` small random actions, then each step the
    model's predicted displacement to the goal, capped at ``max_step`` (and the yaw change
    at the data's per-step spread), given the last context (frame, action) pairs."""

    name = "model"

    def __init__(self, model: InverseModel, config: ReachConfig):
        self.model, self.config = model.eval(), config
        self.context = model.config.context_frames
        if config.context_steps < self.context:
            raise ValueError(f"the model needs {self.context} context steps, the config gives {config.context_steps}")

    def act(self, obs: Observation) -> Choice:
        cfg = self.config
        if len(obs.actions) < cfg.context_steps:
            return Choice(open_command(obs.rng.normal(0.0, cfg.context_std, 3)))
        n = self.context

        def tensor(images: Sequence[np.ndarray]) -> torch.Tensor:
            return torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float().div_(255)

        frames = tensor(obs.frames[-n - 1 : -1])[None]
        actions = torch.from_numpy(np.stack(obs.actions[-n:])[:, : self.model.config.action_dim]).float()[None]
        goal = tensor([obs.scene.goal_image])
        delta = self.model.act(frames, actions, tensor(obs.frames[-1:]), goal)[0].numpy()
        yaw_cap = float(self.model.action_scale[3]) if delta.shape[0] > 3 else 0.0  # a tensor: as a float
        yaw = float(np.clip(delta[3], -yaw_cap, yaw_cap)) if delta.shape[0] > 3 else 0.0
        return Choice(open_command(cap_step(delta[:3], cfg.max_step), yaw))
